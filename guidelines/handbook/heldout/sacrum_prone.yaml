# Held-out guideline: sacrum, longitudinal midline sweep from L5 to the sacral hiatus, patient prone.
id: sacrum_prone
split: heldout
title: Sacrum, prone midline survey down to the sacral hiatus
organ: sacrum
side: midline
patient_position: supine
queries:
  - scan the sacrum
  - find the sacral hiatus for a caudal block
  - ultrasound over the tailbone area, the base of the spine
  - image the sacral bone from L5 downwards
keywords: [sacral, sacral hiatus, caudal, caudal block, sacrococcygeal, tailbone, coccyx, cornua]
notes: >-
  The sacrum is superficial in slim patients, so the force stays low; the hiatus lies between the two sacral
  cornua at the lower end of the median sacral crest.
steps:
  - id: prone
    text: >-
      This exam is done face down: ask the patient to lie prone (lie_prone), with a pillow under the hips if
      needed. If they do not comply, ask once more.
    call:
      tool: voice_guidance
      arguments: {instruction: lie_prone, message: "Please turn over onto your tummy; you can put a pillow under your hips."}
    then: {goto: prone, when: patient_compliant == false, max: 1}
  - id: capture
    text: >-
      Next, take the arm at 30 mm/s to the camera pose (rgbd_overview) and record RGB-D images of the lower
      back and buttocks.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 30}
  - id: plan
    text: >-
      Compute a longitudinal path over the sacrum along the midline, starting on the L5 spinous process
      (l5_spinous) and finishing over the sacral hiatus (sacral_hiatus).
    call:
      tool: plan_trajectory
      arguments: {organ: sacrum, side: midline, start: l5_spinous, end: sacral_hiatus, probe_orientation: longitudinal}
  - id: sweep
    text: Slide the probe down the path at 15 mm/s; 5 N is enough, the bone lies close to the skin.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 15, force_n: 5}
  - id: still
    when: patient_moved == true
    text: >-
      Did the patient move during the pass? Then a request to hold still (hold_still) comes first, and the probe
      slides down the path again, at most two more times.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Just rest there without moving, please. Nearly done."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      The bright sacral surface should give a mean confidence of 0.65. Below that, add 1 N per round up to a
      10 N limit and slide down the path again; three rounds are allowed.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.65, force_step_n: 1, max_force_n: 10}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the sacrum in the frames. The median sacral crest must stay within 5 mm of the middle of the
      image; if not, shift the path by up to 15 mm and slide down it again, two corrections at most.
    call:
      tool: refine_trajectory
      arguments: {organ: sacrum, tolerance_mm: 5, max_shift_mm: 15}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: done
    when: organ_visible == true
    text: When the sacrum and its hiatus have been shown, mark the exam a success.
    call:
      tool: finish
      arguments: {status: success, summary: "Sacrum shown from L5 to the sacral hiatus in a prone midline sweep."}
  - id: give_up
    text: If not, mark the exam failed and explain what went wrong.
    call:
      tool: finish
      arguments: {status: failed, summary: "The sacrum could not be shown."}

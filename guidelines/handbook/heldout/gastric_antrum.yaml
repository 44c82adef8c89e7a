# Held-out guideline: gastric antrum, parasagittal epigastric survey, then right lateral decubitus.
id: gastric_antrum
split: heldout
title: Gastric antrum, parasagittal epigastric survey
organ: stomach
side: right
patient_position: supine
queries:
  - scan the stomach antrum
  - is the stomach empty before anaesthesia? check gastric contents
  - gastric ultrasound for aspiration risk
  - measure the antral cross-sectional area
keywords: [gastric, antrum, antral, stomach contents, aspiration, pocus, pylorus, fasting]
notes: >-
  The antrum lies in a parasagittal plane just right of the midline, behind the left liver lobe and in front
  of the pancreas, aorta and SMA. In the right lateral decubitus the gastric contents run into the antrum, so
  that is the position to try when it cannot be found supine.
steps:
  - id: capture
    text: >-
      Start by recording RGB-D images of the upper abdomen from the camera pose (rgbd_overview), reached at
      40 mm/s.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 40}
  - id: plan
    text: >-
      The target is the antrum of the stomach on the right of the epigastrium. Build a longitudinal
      (parasagittal) path that leaves the xiphoid-navel midpoint (epigastrium) and heads for the right
      midclavicular rib edge (right_costal_margin).
    call:
      tool: plan_trajectory
      arguments: {organ: stomach, side: right, start: epigastrium, end: right_costal_margin, probe_orientation: longitudinal}
  - id: sweep
    text: Move the probe along the path at 10 mm/s, holding 6 N against the skin.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 10, force_n: 6}
  - id: still
    when: patient_moved == true
    text: >-
      When the patient has moved, a quick request to keep still (hold_still) is followed by a fresh pass; two
      passes of this kind at most.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please keep still for a moment, we're almost there."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Good coupling means a mean confidence of at least 0.55. When it falls short, each retry presses 1.5 N
      more, capped at 12 N, with a fresh pass; three retries at most.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.55, force_step_n: 1.5, max_force_n: 12}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the stomach antrum in the frames. Off-centre by more than 10 mm? Then move the path no further
      than 30 mm and make a fresh pass, twice at most.
    call:
      tool: refine_trajectory
      arguments: {organ: stomach, tolerance_mm: 10, max_shift_mm: 30}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: decubitus
    when: organ_visible == false
    text: >-
      Antrum not found? Gastric contents gather there in the right lateral decubitus, so have the patient turn
      right (turn_right) and begin again with the camera images, one time.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_right, message: "Please roll onto your right side and rest there for a minute."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: With the antrum shown, the exam is closed as a success.
    call:
      tool: finish
      arguments: {status: success, summary: "Gastric antrum shown in a parasagittal epigastric survey."}
  - id: give_up
    text: Otherwise the exam is closed as failed, saying why the antrum stayed hidden.
    call:
      tool: finish
      arguments: {status: failed, summary: "The gastric antrum could not be shown."}

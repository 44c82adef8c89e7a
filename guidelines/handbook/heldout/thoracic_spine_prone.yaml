# Held-out guideline: thoracic spine, longitudinal midline sweep from T6 to T12, patient prone.
id: thoracic_spine_prone
split: heldout
title: Thoracic spine, prone midline sweep from T6 to T12
organ: thoracic_spine
side: midline
patient_position: supine
queries:
  - scan the thoracic spine
  - ultrasound of the mid back vertebrae
  - check the spine between the shoulder blades, T6 to T12
  - image the thoracic vertebrae with the patient lying face down
keywords: [thoracic, vertebrae, mid back, upper back, dorsal spine, t6, t12, interscapular]
notes: >-
  Thoracic spinous processes are long and steeply angled, so the midline image is narrow and off-centre
  errors show quickly; raising the arms rotates the shoulder blades away from the spine.
steps:
  - id: prone
    text: >-
      Have the patient lie face down on the bed (lie_prone); if they are still not prone, give the request one
      more time.
    call:
      tool: voice_guidance
      arguments: {instruction: lie_prone, message: "Could you lie on your front for me, with your face in the head rest?"}
    then: {goto: prone, when: patient_position != prone, max: 1}
  - id: capture
    text: >-
      Take the arm at 25 mm/s to the camera pose (rgbd_overview) and record RGB-D images of the upper and
      middle back.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 25}
  - id: plan
    text: >-
      Request a longitudinal path for the thoracic spine in the midline, from the T6 spinous process
      (t6_spinous) down to the T12 spinous process (t12_spinous).
    call:
      tool: plan_trajectory
      arguments: {organ: thoracic_spine, side: midline, start: t6_spinous, end: t12_spinous, probe_orientation: longitudinal}
  - id: arms
    optional: true
    text: >-
      If the shoulder blades are in the way, the patient may stretch both arms up beside the head (arms_up).
    call:
      tool: voice_guidance
      arguments: {instruction: arms_up, message: "If it's comfortable, stretch both arms up beside your head."}
  - id: sweep
    text: Travel down the path at 18 mm/s while the probe presses with 6 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 18, force_n: 6}
  - id: still
    when: patient_moved == true
    text: >-
      Motion during the pass: ask the patient to hold still (hold_still), then travel down the path again; up
      to two repeats.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please stay still, the probe is moving down your back."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Coupling over the spinous processes is judged good from a mean confidence of 0.6. If lower, increase the
      force in 1.5 N increments to at most 11 N and travel down the path again; three increments.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.6, force_step_n: 1.5, max_force_n: 11}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the thoracic spine. The spinous processes should lie within 5 mm of the middle of the image;
      otherwise move the path as much as 15 mm and travel down it again, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: thoracic_spine, tolerance_mm: 5, max_shift_mm: 15}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: done
    when: organ_visible == true
    text: T6 to T12 shown means the exam finishes with success.
    call:
      tool: finish
      arguments: {status: success, summary: "Thoracic spine shown from T6 to T12 in a prone midline sweep."}
  - id: give_up
    text: Otherwise it finishes as failed, and the reason is reported.
    call:
      tool: finish
      arguments: {status: failed, summary: "The thoracic spine could not be shown."}

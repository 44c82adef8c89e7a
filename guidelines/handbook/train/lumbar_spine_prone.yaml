# Training guideline: lumbar spine, longitudinal midline sweep with the patient prone.
id: lumbar_spine_prone
split: train
title: Lumbar spine, longitudinal midline sweep in the prone position
organ: lumbar_spine
side: midline
patient_position: supine
queries:
  - scan the lumbar spine
  - ultrasound of the lower back along the spinous processes
  - I need to see the lumbar vertebrae from T12 down to L5
  - image the spine in the lower back
keywords: [lumbar, vertebrae, spinous processes, lower back, low back, lumbosacral, paraspinal]
notes: >-
  Bony surfaces reflect strongly and cast acoustic shadows, so the accepted mean confidence is lower than for
  soft-tissue organs. No breath hold is needed; breathing moves the lumbar spine very little when prone.
steps:
  - id: prone
    text: >-
      First ask the patient to lie face down (lie_prone). If they are not yet prone, repeat the instruction
      once.
    call:
      tool: voice_guidance
      arguments: {instruction: lie_prone, message: "Please turn over and lie on your front, with your head resting on your hands."}
    then: {goto: prone, when: patient_position != prone, max: 1}
  - id: capture
    text: >-
      Move the robot to the RGB-D overview pose (rgbd_overview) at 35 mm/s and capture the whole back from the
      shoulder blades to the buttocks.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 35}
  - id: plan
    text: >-
      Plan a longitudinal sweep of the lumbar spine in the midline, starting at the spinous process of T12
      (t12_spinous) and ending at the spinous process of L5 (l5_spinous).
    call:
      tool: plan_trajectory
      arguments: {organ: lumbar_spine, side: midline, start: t12_spinous, end: l5_spinous, probe_orientation: longitudinal}
  - id: relax
    optional: true
    text: >-
      Optionally tell the patient that no breath hold is needed and that they can breathe normally
      (breathe_normally) throughout.
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "You don't need to hold your breath for this one, just breathe normally and relax."}
  - id: sweep
    text: Scan along the planned trajectory at 20 mm/s with a contact force of 6 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 20, force_n: 6}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to stay still (hold_still) and repeat the sweep, at most
      twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please keep still for me while the probe moves down your back."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; over bone, contact is good when the mean confidence reaches
      0.45. If it is poor, raise the force by 2 N per attempt, never above 12 N, and repeat the sweep, at most
      three times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.45, force_step_n: 2, max_force_n: 12}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the lumbar spine in the recorded sweep. If the spinous processes lie more than 6 mm from the image
      centre, shift the trajectory by at most 20 mm and repeat the sweep, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: lumbar_spine, tolerance_mm: 6, max_shift_mm: 20}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: done
    when: organ_visible == true
    text: Once the lumbar spine is visualised from T12 to L5, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Lumbar spine visualised from T12 to L5 in a longitudinal midline sweep."}
  - id: give_up
    text: Otherwise finish with status failed and say why the lumbar spine could not be shown.
    call:
      tool: finish
      arguments: {status: failed, summary: "The lumbar spine could not be visualised."}

# Training guideline: left kidney, longitudinal survey through the left flank window.
id: kidney_left_flank
split: train
title: Left kidney, longitudinal survey from the flank
organ: kidney
side: left
patient_position: supine
queries:
  - scan the left kidney
  - can you do an ultrasound of the left kidney for me
  - the patient has left loin pain, please look at the kidney on that side
  - check for hydronephrosis on the left
keywords: [renal, flank, nephro, loin, hydronephrosis]
notes: >-
  The left kidney lies higher and more posterior than the right and is imaged through the spleen; the window
  between the 12th rib and the iliac crest is narrower, so the arm is raised and the patient may need to
  turn onto the right side (left flank up).
steps:
  - id: capture
    text: >-
      Bring the robot to the RGB-D overview pose (rgbd_overview) at 45 mm/s so the camera can capture the
      abdomen and the left flank.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 45}
  - id: plan
    text: >-
      Plan a longitudinal sweep of the left kidney, starting at the left paravertebral point at the level of
      T12 (left_paravertebral_t12) and ending at the tip of the left 12th rib (left_12th_rib_tip).
    call:
      tool: plan_trajectory
      arguments: {organ: kidney, side: left, start: left_paravertebral_t12, end: left_12th_rib_tip, probe_orientation: longitudinal}
  - id: arm
    optional: true
    text: >-
      Optionally ask the patient to raise the left arm above the head (arms_up); this lifts the lower ribs and
      widens the flank window.
    call:
      tool: voice_guidance
      arguments: {instruction: arms_up, message: "Could you lift your left arm and rest it above your head, please?"}
  - id: sweep
    text: Scan along the planned trajectory at 12 mm/s with a contact force of 9 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 12, force_n: 9}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to keep still (hold_still) and repeat the sweep, at most
      twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please stay as still as you can for a moment while the robot scans your left side."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; contact is good when the mean confidence reaches 0.6. If it is
      poor, raise the force by 1.5 N per attempt, never above 15 N, and repeat the sweep, at most three times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.6, force_step_n: 1.5, max_force_n: 15}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the kidney in the recorded sweep. If its centre lies more than 12 mm from the image centre, shift
      the trajectory by at most 35 mm and repeat the sweep, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: kidney, tolerance_mm: 12, max_shift_mm: 35}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: reposition
    when: organ_visible == false
    text: >-
      If the kidney cannot be seen, ask the patient to turn onto the right side (turn_right) so that the left
      flank is uppermost, then start again from the overview capture.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_right, message: "Please roll onto your right side, facing away from the robot, and keep your left arm up."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: Once the kidney is visualised, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Left kidney visualised in a longitudinal flank sweep."}
  - id: give_up
    text: Otherwise finish with status failed and say why the kidney could not be shown.
    call:
      tool: finish
      arguments: {status: failed, summary: "The left kidney could not be visualised."}

# Training guideline: right kidney, longitudinal survey through the right flank window.
id: kidney_right_flank
split: train
title: Right kidney, longitudinal survey from the flank
organ: kidney
side: right
patient_position: supine
queries:
  - scan the right kidney
  - I need an ultrasound of the right kidney
  - please image the right renal area
  - check the kidney on the right side
keywords: [renal, flank, nephro]
notes: >-
  Flank window between the 12th rib and the iliac crest; the right kidney sits slightly lower than the left
  and is imaged through the liver when the patient turns onto the left side.
steps:
  - id: capture
    text: >-
      Bring the robot to the RGB-D overview pose (rgbd_overview) at 40 mm/s so the camera can capture the
      abdomen and the right flank.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 40}
  - id: plan
    text: >-
      Plan a longitudinal sweep of the right kidney, starting at the right paravertebral point at the level of
      T12 (right_paravertebral_t12) and ending at the tip of the right 12th rib (right_12th_rib_tip).
    call:
      tool: plan_trajectory
      arguments: {organ: kidney, side: right, start: right_paravertebral_t12, end: right_12th_rib_tip, probe_orientation: longitudinal}
  - id: sweep
    text: Scan along the planned trajectory at 10 mm/s with a contact force of 8 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 10, force_n: 8}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to lie still (hold_still) and repeat the sweep, at most
      twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please lie still for a moment while the robot scans your right side."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; contact is good when the mean confidence reaches 0.55. If it
      is poor, raise the force by 2 N per attempt, never above 14 N, and repeat the sweep, at most three times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.55, force_step_n: 2, max_force_n: 14}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the kidney in the recorded sweep. If its centre lies more than 10 mm from the image centre, shift
      the trajectory by at most 30 mm and repeat the sweep, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: kidney, tolerance_mm: 10, max_shift_mm: 30}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: reposition
    when: organ_visible == false
    text: >-
      If the kidney cannot be seen, ask the patient to turn onto the left side (turn_left) so that the right
      flank is uppermost, then start again from the overview capture.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_left, message: "Please turn onto your left side and rest your right arm over your head."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: Once the kidney is visualised, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Right kidney visualised in a longitudinal flank sweep."}
  - id: give_up
    text: Otherwise finish with status failed and say why the kidney could not be shown.
    call:
      tool: finish
      arguments: {status: failed, summary: "The right kidney could not be visualised."}

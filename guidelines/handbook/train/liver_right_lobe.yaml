# Training guideline: right lobe of the liver, longitudinal sweep along the right costal margin in breath hold.
id: liver_right_lobe
split: train
title: Liver right lobe, longitudinal sweep below the right costal margin
organ: liver
side: right
patient_position: supine
queries:
  - scan the liver
  - please do an ultrasound of the right lobe of the liver
  - check the liver for fatty infiltration or a focal lesion
  - look at the hepatic parenchyma on the right side
keywords: [hepatic, hepatomegaly, steatosis, fatty liver, parenchyma, right liver]
notes: >-
  The right lobe is scanned in sagittal planes from the midclavicular line out to the midaxillary line.
  Deep inspiration pushes the liver below the costal margin; if the ribs still shadow it, the left lateral
  decubitus lets the liver fall forward.
steps:
  - id: capture
    text: >-
      Move the robot to the RGB-D overview pose (rgbd_overview) at 45 mm/s and capture the chest, the upper
      abdomen and the right side.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 45}
  - id: plan
    text: >-
      Plan a longitudinal sweep of the liver on the right side, starting at the right costal margin on the
      midclavicular line (right_costal_margin) and ending on the right midaxillary line at the 11th rib
      (right_midaxillary_rib11).
    call:
      tool: plan_trajectory
      arguments: {organ: liver, side: right, start: right_costal_margin, end: right_midaxillary_rib11, probe_orientation: longitudinal}
  - id: breath
    text: >-
      Ask the patient to take a deep breath and hold it (breath_hold) for 12 s before each sweep. If the
      breath is not held, ask again, at most twice.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "Breathe in deeply and hold your breath, please.", duration_s: 12}
    then: {goto: breath, when: breath_held == false, max: 2}
  - id: sweep
    text: Scan along the planned trajectory at 20 mm/s with a contact force of 7 N during the breath hold.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 20, force_n: 7}
  - id: release
    text: When the sweep is over, let the patient breathe normally (breathe_normally).
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "Well done, breathe away normally now."}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to lie still (hold_still) and repeat from the breath hold,
      at most twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please keep very still while the robot is moving, and we'll try again."}
    then: {goto: breath, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; contact is good when the mean confidence reaches 0.6. If it
      is poor, raise the force by 2 N per attempt, never above 14 N, and repeat from the breath hold, at most
      three times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.6, force_step_n: 2, max_force_n: 14}
    then: {goto: breath, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the liver in the recorded sweep. If the right lobe lies more than 15 mm off the image centre,
      shift the trajectory by at most 40 mm and repeat from the breath hold, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: liver, tolerance_mm: 15, max_shift_mm: 40}
    then: {goto: breath, when: trajectory_refined == true, max: 2}
  - id: shadow
    when: shadowing == true
    text: >-
      If rib shadowing still covers the liver, ask the patient to turn onto the left side (turn_left) so the
      liver drops away from the ribs, then start again from the overview capture.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_left, message: "Please turn onto your left side and let your right arm rest over your head."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: Once the right lobe of the liver is visualised, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Right liver lobe visualised in a longitudinal sweep in breath hold."}
  - id: give_up
    text: Otherwise finish with status failed and say why the liver could not be shown.
    call:
      tool: finish
      arguments: {status: failed, summary: "The right lobe of the liver could not be visualised."}

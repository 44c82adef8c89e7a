# Training guideline: spleen, left intercostal sweep along the midaxillary line in breath hold.
id: spleen_intercostal
split: train
title: Spleen, left intercostal sweep in breath hold
organ: spleen
side: left
patient_position: supine
queries:
  - scan the spleen
  - is the spleen enlarged? please measure it
  - ultrasound of the left upper quadrant to check for splenomegaly
  - look at the spleen between the left ribs
keywords: [splenic, splenomegaly, intercostal, left upper quadrant, luq]
notes: >-
  The spleen lies posterolaterally under the left 9th to 11th ribs; it is imaged through the intercostal
  spaces along the midaxillary line. A moderate breath hold is enough; a very deep one brings the lung base
  down over the upper pole. Raising the left arm widens the intercostal spaces; turning onto the right side
  brings the spleen forward.
steps:
  - id: capture
    text: >-
      Move the robot to the RGB-D overview pose (rgbd_overview) at 35 mm/s and capture the chest, the abdomen
      and the left side.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 35}
  - id: plan
    text: >-
      Plan an oblique intercostal sweep of the spleen on the left side, starting on the left midaxillary line
      at the 8th rib (left_midaxillary_rib8) and ending on the left midaxillary line at the 11th rib
      (left_midaxillary_rib11).
    call:
      tool: plan_trajectory
      arguments: {organ: spleen, side: left, start: left_midaxillary_rib8, end: left_midaxillary_rib11, probe_orientation: oblique}
  - id: breath
    text: >-
      Ask the patient for a moderate breath in and a hold (breath_hold) of 10 s before each sweep. If the
      breath is not held, repeat the instruction, at most twice.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "Take a normal breath in, not too deep, and hold it for me.", duration_s: 10}
    then: {goto: breath, when: breath_held == false, max: 2}
  - id: sweep
    text: Scan along the planned trajectory at 10 mm/s with a contact force of 7 N during the breath hold.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 10, force_n: 7}
  - id: release
    text: When the sweep is finished, tell the patient to breathe normally (breathe_normally).
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "Lovely, you can breathe normally again."}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to hold still (hold_still) and repeat from the breath
      hold, at most twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please keep still while the probe is on your ribs; we'll do it once more."}
    then: {goto: breath, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; contact is good when the mean confidence reaches 0.55. Over
      the ribs, raise the force only by 1 N per attempt, never above 11 N, and repeat from the breath hold, at
      most three times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.55, force_step_n: 1, max_force_n: 11}
    then: {goto: breath, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the spleen in the recorded sweep. If it lies more than 10 mm off the image centre, shift the
      trajectory by at most 30 mm and repeat from the breath hold, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: spleen, tolerance_mm: 10, max_shift_mm: 30}
    then: {goto: breath, when: trajectory_refined == true, max: 2}
  - id: shadow
    when: shadowing == true
    text: >-
      If rib shadowing crosses the spleen, ask the patient to raise the left arm above the head (arms_up) to
      widen the intercostal spaces and repeat from the breath hold, at most once.
    call:
      tool: voice_guidance
      arguments: {instruction: arms_up, message: "Please lift your left arm up and rest your hand behind your head."}
    then: {goto: breath, max: 1}
  - id: reposition
    when: organ_visible == false
    text: >-
      If the spleen is not visible, ask the patient to turn onto the right side (turn_right) so that the left
      side is uppermost, then start again from the overview capture.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_right, message: "Please roll onto your right side, with your back towards the robot."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: Once the spleen is visualised, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Spleen visualised in a left intercostal sweep in breath hold."}
  - id: give_up
    text: Otherwise finish with status failed and say why the spleen could not be shown.
    call:
      tool: finish
      arguments: {status: failed, summary: "The spleen could not be visualised."}

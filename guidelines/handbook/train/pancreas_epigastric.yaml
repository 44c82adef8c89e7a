# Training guideline: pancreas, transverse epigastric sweep in breath hold.
id: pancreas_epigastric
split: train
title: Pancreas, transverse epigastric sweep in breath hold
organ: pancreas
side: midline
patient_position: supine
queries:
  - scan the pancreas
  - I need to look at the pancreatic head and body
  - ultrasound for suspected pancreatitis
  - check the pancreas below the sternum
keywords: [pancreatic, pancreatitis, epigastric, upper abdomen]
notes: >-
  The pancreas lies at the level of L1-L2 in front of the splenic vein, just below the epigastric midpoint.
  In deep inspiration the left lobe of the liver descends and becomes an acoustic window; gas in the stomach
  and transverse colon is the main problem, which pushing the abdomen out in the breath hold often clears.
steps:
  - id: capture
    text: >-
      Move the robot to the RGB-D overview pose (rgbd_overview) at 40 mm/s and capture the chest and the upper
      abdomen.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 40}
  - id: plan
    text: >-
      Plan a transverse sweep of the pancreas in the midline, starting at the xiphoid process
      (xiphoid_process) and ending at the epigastric midpoint (epigastrium).
    call:
      tool: plan_trajectory
      arguments: {organ: pancreas, side: midline, start: xiphoid_process, end: epigastrium, probe_orientation: transverse}
  - id: breath
    text: >-
      Ask the patient to breathe in deeply and hold the breath (breath_hold) for 15 s before each sweep. If
      the breath is not held, repeat the instruction, at most twice.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "Take a big breath in and hold it, please.", duration_s: 15}
    then: {goto: breath, when: breath_held == false, max: 2}
  - id: sweep
    text: Scan along the planned trajectory slowly, at 8 mm/s with a contact force of 9 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 8, force_n: 9}
  - id: release
    text: After the sweep, let the patient breathe normally again (breathe_normally).
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "And relax, breathe normally."}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to keep still (hold_still) and repeat from the breath
      hold, at most twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please lie as still as you can; we'll repeat that one."}
    then: {goto: breath, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; contact is good when the mean confidence reaches 0.5. If it
      is poor, raise the force by 2 N per attempt, never above 16 N, and repeat from the breath hold, at most
      three times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.5, force_step_n: 2, max_force_n: 16}
    then: {goto: breath, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the pancreas in the recorded sweep. If it lies more than 10 mm off the image centre, shift the
      trajectory by at most 30 mm and repeat from the breath hold, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: pancreas, tolerance_mm: 10, max_shift_mm: 30}
    then: {goto: breath, when: trajectory_refined == true, max: 2}
  - id: shadow
    when: shadowing == true
    text: >-
      If gas shadowing hides the pancreas, ask the patient to breathe in, push the abdomen out and hold it
      (breath_hold) for 12 s, and rescan once it is held, at most once.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "Breathe in and push your tummy out like a balloon, then hold it there.", duration_s: 12}
    then: {goto: sweep, when: breath_held == true, max: 1}
  - id: done
    when: organ_visible == true
    text: Once the pancreas is visualised, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Pancreas visualised in a transverse epigastric sweep in breath hold."}
  - id: give_up
    text: Otherwise finish with status failed and say why the pancreas could not be shown.
    call:
      tool: finish
      arguments: {status: failed, summary: "The pancreas could not be visualised, most likely because of bowel gas."}

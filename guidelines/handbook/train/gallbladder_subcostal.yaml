# Training guideline: gallbladder, right subcostal sweep along the costal margin in deep inspiration.
id: gallbladder_subcostal
split: train
title: Gallbladder, right subcostal sweep in deep inspiration
organ: gallbladder
side: right
patient_position: supine
queries:
  - scan the gallbladder
  - I'd like an ultrasound of the gallbladder to look for stones
  - patient with right upper quadrant pain after fatty meals, check for cholecystitis
  - image the GB under the right ribs
keywords: [gb, biliary, cholecystitis, gallstones, cholelithiasis, subcostal]
notes: >-
  The fasting gallbladder sits in the fossa under the liver; at end-expiration the fundus is often 1-3 cm
  above the costal margin, so every sweep is done in deep inspiration. Rib shadowing means the breath was
  not deep enough; the left lateral decubitus brings the gallbladder out from under the ribs.
steps:
  - id: capture
    text: >-
      Move the robot to the RGB-D overview pose (rgbd_overview) at 35 mm/s and capture the chest and upper
      abdomen.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 35}
  - id: plan
    text: >-
      Plan an oblique subcostal sweep of the gallbladder on the right side, starting at the xiphoid process
      (xiphoid_process) and following the edge of the ribs out to the right costal margin on the
      midclavicular line (right_costal_margin).
    call:
      tool: plan_trajectory
      arguments: {organ: gallbladder, side: right, start: xiphoid_process, end: right_costal_margin, probe_orientation: oblique}
  - id: arm
    optional: true
    text: >-
      Optionally ask the patient to raise the right arm above the head (arms_up) to lift the costal margin a
      little.
    call:
      tool: voice_guidance
      arguments: {instruction: arms_up, message: "If it is comfortable, please put your right arm up above your head."}
  - id: breath
    text: >-
      Before every sweep, ask the patient to breathe in deeply and hold the breath (breath_hold) for 15 s. If
      the breath is not held, give the instruction again, at most twice.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "Take a deep breath in... and hold it there for me.", duration_s: 15}
    then: {goto: breath, when: breath_held == false, max: 2}
  - id: sweep
    text: Scan along the planned trajectory at 15 mm/s with a contact force of 6 N while the breath is held.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 15, force_n: 6}
  - id: release
    text: After the sweep, tell the patient to breathe normally again (breathe_normally).
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "Thank you, you can breathe normally now."}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to hold still (hold_still) and repeat from the breath
      hold, at most twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please try not to move while the robot is scanning; we'll do that part once more."}
    then: {goto: breath, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; contact is good when the mean confidence reaches 0.5. If it
      is poor, raise the force by 1 N per attempt, never above 12 N, and repeat from the breath hold, at most
      three times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.5, force_step_n: 1, max_force_n: 12}
    then: {goto: breath, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the gallbladder in the recorded sweep. If it lies more than 8 mm off the image centre, shift the
      trajectory by at most 25 mm and repeat from the breath hold, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: gallbladder, tolerance_mm: 8, max_shift_mm: 25}
    then: {goto: breath, when: trajectory_refined == true, max: 2}
  - id: shadow
    when: shadowing == true
    text: >-
      If rib shadowing hides the gallbladder, ask for a deeper breath and a longer hold (breath_hold) of
      18 s, and rescan once it is held, at most twice.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "This time breathe in as deeply as you can, even deeper than before, and hold it.", duration_s: 18}
    then: {goto: sweep, when: breath_held == true, max: 2}
  - id: reposition
    when: organ_visible == false
    text: >-
      If the gallbladder is still not visible, ask the patient to turn onto the left side (turn_left), which
      brings the gallbladder down from under the ribs, then start again from the overview capture.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_left, message: "Please roll a little onto your left side, towards me, and stay there."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: Once the gallbladder is visualised, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Gallbladder visualised in a right subcostal sweep in deep inspiration."}
  - id: give_up
    text: Otherwise finish with status failed and say why the gallbladder could not be shown.
    call:
      tool: finish
      arguments: {status: failed, summary: "The gallbladder could not be visualised."}

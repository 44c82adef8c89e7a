# Held-out guideline: main portal vein, right subcostal oblique sweep in breath hold.
id: portal_vein_subcostal
split: heldout
title: Portal vein, oblique right subcostal view with suspended respiration
organ: portal_vein
side: right
patient_position: supine
queries:
  - image the portal vein
  - check portal venous flow in this cirrhotic patient
  - could there be a thrombus in the main portal vein?
  - measure the portal vein diameter for portal hypertension
keywords: [portal, hepatic hilum, porta hepatis, portal hypertension, thrombosis, cirrhosis]
notes: >-
  The main portal vein runs obliquely from the confluence behind the pancreatic neck to the porta hepatis;
  a subcostal oblique plane in suspended inspiration shows it along its length.
steps:
  - id: capture
    text: >-
      Open with the camera survey. Drive the arm at 40 mm/s to the camera pose (rgbd_overview); its RGB-D
      views should cover the lower chest and the right upper abdomen.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 40}
  - id: plan
    text: >-
      Request an oblique path for the portal vein on the right, beginning at the midpoint between xiphoid and
      navel (epigastrium) and climbing to where the midclavicular line meets the right ribs
      (right_costal_margin).
    call:
      tool: plan_trajectory
      arguments: {organ: portal_vein, side: right, start: epigastrium, end: right_costal_margin, probe_orientation: oblique}
  - id: breath
    text: >-
      Each pass happens with respiration suspended: instruct a full inhalation held for 12 s (breath_hold).
      When the patient fails to hold, give that instruction again, up to two more times.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "Fill your lungs with air and keep it in until I say so.", duration_s: 12}
    then: {goto: breath, when: breath_held == false, max: 2}
  - id: sweep
    text: Drive the probe over the path at 10 mm/s, pressing with 7 N, while the breath is suspended.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 10, force_n: 7}
  - id: release
    text: Straight after the pass, let the patient resume ordinary breathing (breathe_normally).
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "That's it, let the air out and breathe as usual."}
  - id: still
    when: patient_moved == true
    text: >-
      Movement during the pass blurs the vessel. Should that happen, request stillness (hold_still) and go back
      to the suspended breath, two times at most.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Try not to shift on the bed, we'll take that picture again."}
    then: {goto: breath, max: 2}
  - id: contact
    text: >-
      Judge coupling from the confidence map with 0.6 as the required mean. With weak coupling, add 1.5 N on
      each try, with 13 N as the hard ceiling, and restart from the suspended breath; three tries are allowed.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.6, force_step_n: 1.5, max_force_n: 13}
    then: {goto: breath, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Locate the portal vein in the frames. A miss of more than 6 mm from the middle of the image means moving
      the path by no more than 20 mm and restarting from the suspended breath, twice at most.
    call:
      tool: refine_trajectory
      arguments: {organ: portal_vein, tolerance_mm: 6, max_shift_mm: 20}
    then: {goto: breath, when: trajectory_refined == true, max: 2}
  - id: shadow
    when: shadowing == true
    text: >-
      Rib or gas shadows over the hilum call for more lung volume: request a bigger inhalation held for 15 s
      (breath_hold) and, if it is held, drive the path once more, one time only.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "One more time, breathe in as far as you can and keep it there.", duration_s: 15}
    then: {goto: sweep, when: breath_held == true, max: 1}
  - id: reposition
    when: organ_visible == false
    text: >-
      With the vein still out of view, have the patient roll towards the left (turn_left) and redo everything
      from the camera survey, once.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_left, message: "Please roll partly onto your left side; a pillow behind your back can help."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: When the portal vein is shown along its length, end the exam as a success.
    call:
      tool: finish
      arguments: {status: success, summary: "Main portal vein shown in an oblique right subcostal view in suspended inspiration."}
  - id: give_up
    text: If none of that worked, end the exam as failed and state the reason.
    call:
      tool: finish
      arguments: {status: failed, summary: "The portal vein could not be shown."}

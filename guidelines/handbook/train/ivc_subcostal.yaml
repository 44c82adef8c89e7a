# Training guideline: inferior vena cava, longitudinal subxiphoid sweep just right of the midline.
id: ivc_subcostal
split: train
title: Inferior vena cava, longitudinal subxiphoid sweep
organ: ivc
side: right
patient_position: supine
queries:
  - scan the IVC
  - assess the inferior vena cava diameter and collapsibility
  - check volume status with an IVC ultrasound
  - look at the vena cava below the xiphoid
keywords: [inferior vena cava, vena cava, caval, collapsibility, volume status, subxiphoid]
notes: >-
  The IVC runs just right of the midline and enters the right atrium under the xiphoid. It is compressible,
  so the force stays low and the maximum is kept well below that of the aorta. A short breath hold can
  steady the image but is not required; the left lateral decubitus opens a view through the liver.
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
      Plan a longitudinal sweep of the IVC just right of the midline, on the right side, starting at the
      xiphoid process (xiphoid_process) and ending at the epigastric midpoint (epigastrium).
    call:
      tool: plan_trajectory
      arguments: {organ: ivc, side: right, start: xiphoid_process, end: epigastrium, probe_orientation: longitudinal}
  - id: breath
    optional: true
    text: >-
      Optionally ask the patient to breathe in gently and hold (breath_hold) for 25 s to steady the vessel. If
      the breath is not held, ask once more.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "Breathe in gently and hold it for a few seconds.", duration_s: 25}
    then: {goto: breath, when: breath_held == false, max: 1}
  - id: sweep
    text: Scan along the planned trajectory at 8 mm/s with a light contact force of 5 N so the vein is not compressed.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 8, force_n: 5}
  - id: release
    when: breath_held == true
    text: If the patient was holding the breath, tell them to breathe normally (breathe_normally).
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "Thank you, breathe normally now."}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to keep still (hold_still) and repeat the sweep, at most
      twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please stay still for a moment while the robot scans just under your ribs."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; contact is good when the mean confidence reaches 0.5. If it
      is poor, raise the force by 1 N per attempt, never above 8 N because firm pressure flattens the IVC,
      and repeat the sweep, at most three times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.5, force_step_n: 1, max_force_n: 8}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the IVC in the recorded sweep. If it lies more than 5 mm off the image centre, shift the
      trajectory by at most 15 mm and repeat the sweep, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: ivc, tolerance_mm: 5, max_shift_mm: 15}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: reposition
    when: organ_visible == false
    text: >-
      If the IVC is not visible, ask the patient to turn onto the left side (turn_left) to open a view through
      the liver, then start again from the overview capture.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_left, message: "Please turn onto your left side and make yourself comfortable."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: Once the IVC is visualised, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Inferior vena cava visualised in a longitudinal subxiphoid sweep."}
  - id: give_up
    text: Otherwise finish with status failed and say why the IVC could not be shown.
    call:
      tool: finish
      arguments: {status: failed, summary: "The inferior vena cava could not be visualised."}

# Held-out guideline: FAST, left upper quadrant view of the splenorenal recess.
id: fast_luq
split: heldout
title: FAST left upper quadrant, splenorenal recess
organ: splenorenal_recess
side: left
patient_position: supine
queries:
  - FAST exam, left upper quadrant view
  - trauma patient, check for fluid around the spleen
  - blunt abdominal injury, is there free fluid between spleen and left kidney?
  - run the LUQ part of the trauma sonography protocol
keywords: [fast, efast, trauma, blunt trauma, splenic injury, free fluid, perisplenic, hemoperitoneum, luq, splenorenal]
notes: >-
  The left window is more posterior and higher than the right one ("knuckles to the bed"); the spleen is
  small, so rib shadows are common and a short inspiratory hold helps. Trauma patients stay supine.
steps:
  - id: capture
    text: >-
      Go first to the camera pose (rgbd_overview) at 45 mm/s to grab RGB-D pictures of the torso and the left
      side of the chest.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 45}
  - id: plan
    text: >-
      Plan the splenorenal recess window on the left in a longitudinal (coronal) plane, beginning at rib 8 on
      the left midaxillary line (left_midaxillary_rib8) and ending at rib 11 on that line
      (left_midaxillary_rib11), kept well posterior.
    call:
      tool: plan_trajectory
      arguments: {organ: splenorenal_recess, side: left, start: left_midaxillary_rib8, end: left_midaxillary_rib11, probe_orientation: longitudinal}
  - id: sweep
    text: Time matters in trauma; run the path at 20 mm/s with 7 N on the probe.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 20, force_n: 7}
  - id: release
    when: breath_held == true
    text: If that run was done with the breath held, the patient may now let it go and breathe normally (breathe_normally).
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "Okay, let that breath go now."}
  - id: still
    when: patient_moved == true
    text: >-
      Should the patient have moved, request that they hold still (hold_still) and run the path a single
      further time.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Try to keep still just for a moment, you're doing fine."}
    then: {goto: sweep, max: 1}
  - id: contact
    text: >-
      Accept coupling once the mean confidence is 0.5 or above. Otherwise press 1.5 N harder per retry, 12 N
      being the ceiling, and run the path again; two retries at most.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.5, force_step_n: 1.5, max_force_n: 12}
    then: {goto: sweep, when: contact_adjusted == true, max: 2}
  - id: refine
    text: >-
      Find the splenorenal recess between spleen and left kidney in the frames. If it is over 12 mm off the
      middle of the image, move the path up to 35 mm for one extra run.
    call:
      tool: refine_trajectory
      arguments: {organ: splenorenal_recess, tolerance_mm: 12, max_shift_mm: 35}
    then: {goto: sweep, when: trajectory_refined == true, max: 1}
  - id: ribs
    when: shadowing == true
    text: >-
      When ribs or lung shadow the recess, ask for a breath in held for 8 s (breath_hold); once the patient
      holds it, run the path again, two times at most.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "Breathe in and keep it in for a few seconds if you can.", duration_s: 8}
    then: {goto: sweep, when: breath_held == true, max: 2}
  - id: done
    when: organ_visible == true
    text: A clear view of the recess, with or without fluid, is a success; end the exam that way.
    call:
      tool: finish
      arguments: {status: success, summary: "Splenorenal recess shown in the FAST left upper quadrant window."}
  - id: give_up
    text: Without one, end the exam as failed and alert the clinician straight away.
    call:
      tool: finish
      arguments: {status: failed, summary: "The splenorenal recess could not be shown; clinician review needed."}

# Held-out guideline: left lobe of the liver, sagittal fan of planes from the xiphoid to the left costal margin.
id: liver_left_lobe_epigastric
split: heldout
title: Left lobe of the liver, epigastric sagittal survey during inspiration
organ: liver
side: midline
patient_position: supine
queries:
  - scan the left lobe of the liver
  - look at the left hepatic lobe under the breastbone
  - is there a lesion in the left liver lobe, segments 2 and 3?
  - epigastric liver ultrasound, left side of the liver
keywords: [hepatic, left lobe, left hepatic lobe, left liver, segment 2, segment 3, epigastric, subxiphoid, caudate]
notes: >-
  The left lobe lies under the xiphoid and extends towards the left costal margin; sagittal planes moved from
  the midline to the left cover segments 2, 3 and the caudate lobe. Inspiration lowers it out from under the
  sternum.
steps:
  - id: capture
    text: >-
      Send the arm at 35 mm/s to the camera pose (rgbd_overview) first; from there the RGB-D images should show
      the lower sternum and the whole epigastric region.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 35}
  - id: plan
    text: >-
      Lay out a path for the liver in the midline region with the probe longitudinal (sagittal), so the planes
      fan out from the tip of the sternum (xiphoid_process) towards the left midclavicular point on the rib
      edge (left_costal_margin).
    call:
      tool: plan_trajectory
      arguments: {organ: liver, side: midline, start: xiphoid_process, end: left_costal_margin, probe_orientation: longitudinal}
  - id: breath
    text: >-
      Before each pass, the patient inhales and stops breathing for 10 s (breath_hold). If they cannot manage
      it, repeat the request; two repeats are the limit.
    call:
      tool: voice_guidance
      arguments: {instruction: breath_hold, message: "Please breathe in and then stop breathing for a moment.", duration_s: 10}
    then: {goto: breath, when: breath_held == false, max: 2}
  - id: sweep
    text: With the breath stopped, scan the left lobe by moving the probe along the path at 10 mm/s, applying 6 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 10, force_n: 6}
  - id: release
    text: Then invite the patient to resume quiet breathing, telling them to breathe normally (breathe_normally).
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "Lovely, carry on breathing as normal."}
  - id: still
    when: patient_moved == true
    text: >-
      Any movement during the pass means asking the patient to stay motionless (hold_still) and returning to
      the inspiration step; allow this twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please stay nice and still for me, we'll take that one again."}
    then: {goto: breath, max: 2}
  - id: contact
    text: >-
      Require a mean confidence of 0.6 before accepting the coupling. Short of that, increase the pressure by
      1 N each round, capped at 10 N, and go back to the inspiration step; three rounds at most.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.6, force_step_n: 1, max_force_n: 10}
    then: {goto: breath, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the left lobe of the liver. If it drifts over 12 mm away from the middle of the picture, let the
      path move by as much as 30 mm and go back to the inspiration step, twice at most.
    call:
      tool: refine_trajectory
      arguments: {organ: liver, tolerance_mm: 12, max_shift_mm: 30}
    then: {goto: breath, when: trajectory_refined == true, max: 2}
  - id: done
    when: organ_visible == true
    text: A left lobe seen from the xiphoid to the left rib edge means the exam ends as a success.
    call:
      tool: finish
      arguments: {status: success, summary: "Left hepatic lobe surveyed in sagittal epigastric planes during inspiration."}
  - id: give_up
    text: Anything else ends the exam as failed, with the reason given.
    call:
      tool: finish
      arguments: {status: failed, summary: "The left lobe of the liver could not be surveyed."}

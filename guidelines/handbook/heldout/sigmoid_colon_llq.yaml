# Held-out guideline: sigmoid colon, transverse compression survey of the left lower quadrant.
id: sigmoid_colon_llq
split: heldout
title: Sigmoid colon, left lower quadrant compression survey
organ: sigmoid_colon
side: left
patient_position: supine
queries:
  - scan the sigmoid colon
  - suspected diverticulitis, pain in the left iliac fossa
  - LLQ pain in an older patient, look at the bowel wall
  - ultrasound of the left lower abdomen for colon inflammation
keywords: [sigmoid, colon, bowel, diverticulitis, diverticula, llq, left lower quadrant, left iliac fossa]
notes: >-
  The sigmoid lies in the left iliac fossa between the umbilicus and the left ASIS; a relaxed abdominal wall
  and steady compression displace small-bowel loops over it.
steps:
  - id: capture
    text: >-
      Begin at the camera pose (rgbd_overview), approached at 35 mm/s, and record the RGB-D images of the lower
      abdomen.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 35}
  - id: plan
    text: >-
      The sigmoid colon is on the left. Generate a transverse path from the navel (umbilicus) out to the left
      anterior superior iliac spine (left_asis).
    call:
      tool: plan_trajectory
      arguments: {organ: sigmoid_colon, side: left, start: umbilicus, end: left_asis, probe_orientation: transverse}
  - id: relax
    optional: true
    text: >-
      It can help to ask the patient to breathe normally and slowly (breathe_normally) so the belly stays soft
      under the probe.
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "Just breathe slowly and let your tummy relax as much as you can."}
  - id: sweep
    text: Press with 7 N and advance the probe along the path at 8 mm/s.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 8, force_n: 7}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient winced or shifted, ask them kindly to hold still (hold_still) and advance along the path
      again, limited to two repeats.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Sorry if that's tender. Please try to stay still for me."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Compression check: a mean confidence of 0.5 is the target. Until it is met, press 2 N more on each
      retry, staying at or below 15 N, and advance along the path again; three retries.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.5, force_step_n: 2, max_force_n: 15}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the sigmoid colon in the frames. If its wall sits over 10 mm from the middle of the image, move
      the path up to 30 mm and advance along it again, two corrections at most.
    call:
      tool: refine_trajectory
      arguments: {organ: sigmoid_colon, tolerance_mm: 10, max_shift_mm: 30}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: done
    when: organ_visible == true
    text: The exam is a success once the sigmoid has been shown; end it so.
    call:
      tool: finish
      arguments: {status: success, summary: "Sigmoid colon shown in a left lower quadrant compression survey."}
  - id: give_up
    text: In the remaining cases end it as failed, giving the reason.
    call:
      tool: finish
      arguments: {status: failed, summary: "The sigmoid colon could not be shown."}

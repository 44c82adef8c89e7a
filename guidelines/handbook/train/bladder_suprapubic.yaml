# Training guideline: urinary bladder, transverse suprapubic sweep in the midline.
id: bladder_suprapubic
split: train
title: Urinary bladder, transverse suprapubic sweep
organ: bladder
side: midline
patient_position: supine
queries:
  - scan the bladder
  - how much urine is left in the bladder after voiding
  - do a bladder ultrasound above the pubic bone
  - measure the post-void residual volume
keywords: [urinary, vesical, pvr, residual volume, suprapubic, pelvis]
notes: >-
  Best with a full bladder; the transverse planes run from the pubic symphysis towards the umbilicus and the
  dome usually ends well below it. A full bladder is tender, so the force is low and raised only in small
  steps. An empty bladder cannot be found by repositioning, so the scan ends.
steps:
  - id: capture
    text: >-
      Move the robot to the RGB-D overview pose (rgbd_overview) at 30 mm/s and capture the lower abdomen and
      the pelvis.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 30}
  - id: plan
    text: >-
      Plan a transverse sweep of the bladder in the midline, starting just above the pubic symphysis
      (pubic_symphysis) and moving up towards the umbilicus (umbilicus).
    call:
      tool: plan_trajectory
      arguments: {organ: bladder, side: midline, start: pubic_symphysis, end: umbilicus, probe_orientation: transverse}
  - id: reassure
    optional: true
    text: >-
      Optionally warn the patient that the probe will press gently over a full bladder and ask them to keep
      still (hold_still).
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "You may feel a little pressure low on your tummy; it will be quick, just stay still."}
  - id: sweep
    text: Scan along the planned trajectory at 12 mm/s with a gentle contact force of 5 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 12, force_n: 5}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to hold still (hold_still) and repeat the sweep, at most
      twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Sorry, I need you to keep still for a moment longer."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; contact is good when the mean confidence reaches 0.65. If it
      is poor, raise the force by 1 N per attempt, never above 9 N, and repeat the sweep, at most three times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.65, force_step_n: 1, max_force_n: 9}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Segment the bladder in the recorded sweep. If its centre lies more than 12 mm from the image centre,
      shift the trajectory by at most 30 mm and repeat the sweep, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: bladder, tolerance_mm: 12, max_shift_mm: 30}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: done
    when: organ_visible == true
    text: Once the bladder is visualised from the base to the dome, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Urinary bladder visualised in a transverse suprapubic sweep."}
  - id: give_up
    text: >-
      Otherwise finish with status failed and say why the bladder could not be shown, for example that it
      appears empty.
    call:
      tool: finish
      arguments: {status: failed, summary: "The bladder could not be visualised; it may be empty."}

# Fixture: invalid UTF-8 (a Latin-1 byte in the title, line 4) must be refused with file:line.
id: invalid_utf8
split: train
title: Test bladder sweep café
organ: bladder
side: midline
patient_position: supine
queries:
  - scan the bladder
  - image the urinary bladder
  - bladder ultrasound please
steps:
  - id: capture
    text: Move to the overview pose (rgbd_overview) at 30 mm/s.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 30}
  - id: plan
    text: Plan a transverse sweep of the bladder in the midline from the pubic symphysis (pubic_symphysis) to the umbilicus (umbilicus).
    call:
      tool: plan_trajectory
      arguments: {organ: bladder, side: midline, start: pubic_symphysis, end: umbilicus, probe_orientation: transverse}
  - id: sweep
    text: Sweep at 15 mm/s with 6 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 15, force_n: 6}
  - id: contact
    text: Require a mean confidence of 0.5; raise the force by 1 N up to 10 N and sweep again, at most twice.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.5, force_step_n: 1, max_force_n: 10}
    then: {goto: sweep, when: contact_adjusted == true, max: 2}
  - id: done
    when: contact == good
    text: Finish with success.
    call:
      tool: finish
      arguments: {status: success}
  - id: give_up
    text: Otherwise finish as failed.
    call:
      tool: finish
      arguments: {status: failed}

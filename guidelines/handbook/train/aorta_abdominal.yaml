# Training guideline: abdominal aorta, transverse midline sweep from the xiphoid to the umbilicus.
id: aorta_abdominal
split: train
title: Abdominal aorta, transverse midline sweep from xiphoid to umbilicus
organ: aorta
side: midline
patient_position: supine
queries:
  - scan the abdominal aorta
  - screen this patient for an abdominal aortic aneurysm
  - can you measure the aortic diameter in the abdomen
  - image the aorta down to the bifurcation
keywords: [aaa, aneurysm, aortic, abdominal aortic aneurysm, vascular]
notes: >-
  The aorta lies just left of the midline on the vertebral bodies and bifurcates near the umbilicus. Bowel gas
  is the usual obstacle: firm, steady pressure displaces it, which is why the force is raised in larger steps
  here; the left lateral decubitus gives a coronal view through the liver when the midline fails.
steps:
  - id: capture
    text: >-
      Move the robot to the RGB-D overview pose (rgbd_overview) at 40 mm/s and capture the abdomen from the
      lower ribs to the pelvis.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 40}
  - id: plan
    text: >-
      Plan a transverse sweep of the aorta in the midline, starting at the xiphoid process (xiphoid_process)
      and ending at the umbilicus (umbilicus).
    call:
      tool: plan_trajectory
      arguments: {organ: aorta, side: midline, start: xiphoid_process, end: umbilicus, probe_orientation: transverse}
  - id: sweep
    text: Scan along the planned trajectory at 15 mm/s with a contact force of 10 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 15, force_n: 10}
  - id: still
    when: patient_moved == true
    text: >-
      If the patient moved during the sweep, ask them to keep still (hold_still) and repeat the sweep, at most
      twice.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "Please try to stay still, the robot needs to press a little firmly on your tummy."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Check probe contact on the confidence map; contact is good when the mean confidence reaches 0.5. Bowel
      gas lowers the confidence, so if it is poor raise the force by 2.5 N per attempt, never above 18 N, and
      repeat the sweep, at most four times.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.5, force_step_n: 2.5, max_force_n: 18}
    then: {goto: sweep, when: contact_adjusted == true, max: 4}
  - id: refine
    text: >-
      Segment the aorta in the recorded sweep. If it lies more than 6 mm off the image centre, shift the
      trajectory by at most 25 mm and repeat the sweep, at most twice.
    call:
      tool: refine_trajectory
      arguments: {organ: aorta, tolerance_mm: 6, max_shift_mm: 25}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: reposition
    when: organ_visible == false
    text: >-
      If bowel gas still hides the aorta, ask the patient to turn onto the left side (turn_left) for a view
      through the liver, then start again from the overview capture.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_left, message: "Please roll over onto your left side for me; this helps us see past the gas in your bowel."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: Once the aorta is visualised from the xiphoid to the umbilicus, finish the examination with status success.
    call:
      tool: finish
      arguments: {status: success, summary: "Abdominal aorta visualised in a transverse midline sweep."}
  - id: give_up
    text: Otherwise finish with status failed and say why the aorta could not be shown.
    call:
      tool: finish
      arguments: {status: failed, summary: "The abdominal aorta could not be visualised."}

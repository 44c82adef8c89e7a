# Held-out guideline: appendix, graded-compression sweep of the right lower quadrant.
id: appendix_rlq
split: heldout
title: Appendix, graded compression across the right lower quadrant
organ: appendix
side: right
patient_position: supine
queries:
  - look for appendicitis
  - ultrasound the appendix, the child has pain near McBurney's point
  - RLQ tenderness and fever, is the appendix inflamed?
  - find the appendix with graded compression
keywords: [appendicitis, mcburney, rlq, right lower quadrant, graded compression, caecum, cecum]
notes: >-
  Graded compression: the probe presses slowly and progressively to push bowel gas and loops aside until the
  non-compressible appendix appears. A retrocaecal appendix is easier to reach in a left posterior oblique
  position.
steps:
  - id: capture
    text: >-
      Begin with a camera survey: send the arm to the camera pose (rgbd_overview), travelling at 30 mm/s, and
      take RGB-D images of the lower abdomen and both hips.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 30}
  - id: plan
    text: >-
      Ask the planner for a path over the appendix on the right side, with the probe held transverse, from
      the navel (umbilicus) towards the right anterior superior iliac spine (right_asis), which crosses
      McBurney's point.
    call:
      tool: plan_trajectory
      arguments: {organ: appendix, side: right, start: umbilicus, end: right_asis, probe_orientation: transverse}
  - id: sweep
    text: >-
      Drive the probe over that path very slowly, 5 mm/s, pressing with 6 N to begin the graded compression.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 5, force_n: 6}
  - id: still
    when: patient_moved == true
    text: >-
      A tender abdomen often makes the patient flinch. When movement spoiled the pass, calmly ask for stillness
      (hold_still) and drive the path once more; do this no more than two times.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "I know it's sore there. Try to stay still, it helps us finish sooner."}
    then: {goto: sweep, max: 2}
  - id: compress
    text: >-
      Graded compression step: read the confidence map, where 0.6 mean confidence counts as good coupling.
      While coupling stays weak, press a further 2 N each time, stopping at a ceiling of 15 N, and drive the
      path again; allow four such increments.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.6, force_step_n: 2, max_force_n: 15}
    then: {goto: sweep, when: contact_adjusted == true, max: 4}
  - id: soften
    when: force_limit_reached == true
    text: >-
      Once the ceiling force is reached, a tense abdominal wall is usually the cause: have the patient breathe
      out slowly and let the belly go soft (breathe_normally), then give the path one last pass.
    call:
      tool: voice_guidance
      arguments: {instruction: breathe_normally, message: "Breathe out slowly and let your tummy go floppy for me."}
    then: {goto: sweep, max: 1}
  - id: refine
    text: >-
      Look for the appendix in the recorded frames. Should it sit over 8 mm away from the middle of the image,
      move the path by up to 20 mm and take another pass; two corrections are the limit.
    call:
      tool: refine_trajectory
      arguments: {organ: appendix, tolerance_mm: 8, max_shift_mm: 20}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: retrocaecal
    when: organ_visible == false
    text: >-
      No appendix found? It may lie behind the caecum. Have the patient roll towards their left (turn_left)
      and go back to the camera survey, a single time only.
    call:
      tool: voice_guidance
      arguments: {instruction: turn_left, message: "Could you roll a little towards your left side? Take your time."}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: With the appendix on screen, close the exam and report success.
    call:
      tool: finish
      arguments: {status: success, summary: "Appendix identified with graded compression in the right lower quadrant."}
  - id: give_up
    text: In any other case close the exam as failed, noting what kept the appendix hidden.
    call:
      tool: finish
      arguments: {status: failed, summary: "The appendix could not be identified in the right lower quadrant."}

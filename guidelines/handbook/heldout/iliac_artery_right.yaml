# Held-out guideline: right common iliac artery, transverse tracking from the bifurcation to the groin.
id: iliac_artery_right
split: heldout
title: Right common iliac artery, transverse tracking from the aortic bifurcation
organ: common_iliac_artery
side: right
patient_position: supine
queries:
  - scan the right iliac artery
  - follow the right common iliac artery from the bifurcation down towards the groin
  - is there an iliac aneurysm on the right?
  - claudication in the right leg, check the iliac vessels for stenosis
keywords: [iliac, common iliac, iliac aneurysm, peripheral arterial disease, pad, stenosis, bifurcation]
notes: >-
  The aorta divides near the umbilicus; the right common iliac artery runs inferolaterally towards the pelvic
  brim and continues as the external iliac artery, which reaches the mid-inguinal point. Bowel loops lie over
  it, so moderate pressure is used.
steps:
  - id: capture
    text: >-
      To start, the arm travels at 50 mm/s to the camera pose (rgbd_overview) and the RGB-D images of the
      abdomen, pelvis and groins are taken.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 50}
  - id: plan
    text: >-
      Ask the planner to track the common iliac artery on the right side with a transverse probe: the path
      opens at the navel (umbilicus), just below the aortic bifurcation, and closes at the mid-point of the
      right groin (right_inguinal_midpoint).
    call:
      tool: plan_trajectory
      arguments: {organ: common_iliac_artery, side: right, start: umbilicus, end: right_inguinal_midpoint, probe_orientation: transverse}
  - id: reassure
    optional: true
    text: >-
      If helpful, tell the patient what is coming and ask them to lie quietly (hold_still) before the probe
      moves.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "The probe will now travel from your belly button down to your right groin. Please lie quietly."}
  - id: sweep
    text: Follow the path with the probe at 12 mm/s and a pressing force of 9 N.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 12, force_n: 9}
  - id: still
    when: patient_moved == true
    text: >-
      Whenever the patient shifted mid-pass, say that they should hold still (hold_still), then follow the path
      again; no more than two repeats.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "You moved a little there; please keep still and we'll go again."}
    then: {goto: sweep, max: 2}
  - id: contact
    text: >-
      Bowel gas over the vessel shows up as low confidence; treat 0.55 as the acceptable mean. Below it, step
      the pressure up 2 N at a time to no more than 17 N and follow the path again, three retries at most.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.55, force_step_n: 2, max_force_n: 17}
    then: {goto: sweep, when: contact_adjusted == true, max: 3}
  - id: refine
    text: >-
      Find the lumen of the common iliac artery in the frames. The vessel should stay within 6 mm of the middle of the image;
      otherwise displace the path up to 25 mm and follow it again, twice at most.
    call:
      tool: refine_trajectory
      arguments: {organ: common_iliac_artery, tolerance_mm: 6, max_shift_mm: 25}
    then: {goto: sweep, when: trajectory_refined == true, max: 2}
  - id: done
    when: organ_visible == true
    text: If the artery was tracked to the groin, the exam ends with success.
    call:
      tool: finish
      arguments: {status: success, summary: "Right common iliac artery tracked in transverse section from the bifurcation."}
  - id: give_up
    text: In all other cases the exam ends as failed, with a note on what obscured the vessel.
    call:
      tool: finish
      arguments: {status: failed, summary: "The right common iliac artery could not be tracked."}

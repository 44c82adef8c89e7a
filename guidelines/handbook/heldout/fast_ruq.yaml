# Held-out guideline: FAST, right upper quadrant view of the hepatorenal recess (Morison's pouch).
id: fast_ruq
split: heldout
title: FAST right upper quadrant, hepatorenal recess (Morison's pouch)
organ: hepatorenal_recess
side: right
patient_position: supine
queries:
  - FAST exam, right upper quadrant view
  - trauma patient, look for free fluid in Morison's pouch
  - is there blood between the liver and right kidney after the car crash?
  - do the RUQ window of the focused assessment with sonography for trauma
keywords: [fast, efast, trauma, free fluid, morison, morisons pouch, hemoperitoneum, ruq, hepatorenal]
notes: >-
  Coronal plane on the right midaxillary line between the 8th and 11th ribs; free fluid collects first in
  the hepatorenal recess. Trauma patients are not rolled (possible spinal injury) and the exam is quick.
steps:
  - id: capture
    text: >-
      First the camera pose (rgbd_overview): move there at 50 mm/s and grab RGB-D pictures of the torso and
      the right side of the chest.
    call:
      tool: execute_robot
      arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 50}
  - id: plan
    text: >-
      Plan the hepatorenal recess window on the right with a longitudinal (coronal) probe, from the 8th rib on
      the right midaxillary line (right_midaxillary_rib8) down to rib 11 on that same line
      (right_midaxillary_rib11).
    call:
      tool: plan_trajectory
      arguments: {organ: hepatorenal_recess, side: right, start: right_midaxillary_rib8, end: right_midaxillary_rib11, probe_orientation: longitudinal}
  - id: sweep
    text: FAST is time-critical, so run the path briskly at 25 mm/s with 6 N on the probe.
    call:
      tool: execute_robot
      arguments: {target: trajectory, purpose: scan, speed_mm_s: 25, force_n: 6}
  - id: still
    when: patient_moved == true
    text: >-
      A restless patient spoils the view; say hold still (hold_still) and run the path one more time only.
    call:
      tool: voice_guidance
      arguments: {instruction: hold_still, message: "You're doing well. Keep as still as you can for a few seconds."}
    then: {goto: sweep, max: 1}
  - id: contact
    text: >-
      Coupling counts as acceptable at a mean confidence of 0.5. If weaker, push 2 N harder per retry without
      exceeding 12 N and run the path again, limited to two retries.
    call:
      tool: adjust_contact
      arguments: {min_confidence: 0.5, force_step_n: 2, max_force_n: 12}
    then: {goto: sweep, when: contact_adjusted == true, max: 2}
  - id: refine
    text: >-
      Find the hepatorenal recess between liver and right kidney in the frames; a loose tolerance of 15 mm
      suffices, and an off-centre recess lets the path move up to 40 mm for one extra run.
    call:
      tool: refine_trajectory
      arguments: {organ: hepatorenal_recess, tolerance_mm: 15, max_shift_mm: 40}
    then: {goto: sweep, when: trajectory_refined == true, max: 1}
  - id: ribs
    when: shadowing == true
    text: >-
      Rib shadows across the recess: if the injuries allow, have the patient lift the right arm over the head
      (arms_up) to open the rib spaces, then run the path once more. Never roll a trauma patient.
    call:
      tool: voice_guidance
      arguments: {instruction: arms_up, message: "If you can, gently lift your right arm up over your head. Stop if it hurts."}
    then: {goto: sweep, max: 1}
  - id: done
    when: organ_visible == true
    text: A clear view of the recess, with or without fluid, ends the exam as a success.
    call:
      tool: finish
      arguments: {status: success, summary: "Hepatorenal recess shown in the FAST right upper quadrant window."}
  - id: give_up
    text: Without such a view, end the exam as failed and hand over to the clinician at once.
    call:
      tool: finish
      arguments: {status: failed, summary: "The hepatorenal recess could not be shown; clinician review needed."}

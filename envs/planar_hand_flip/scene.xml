<!--
  planar_hand_flip (our earlier, harder variant of the paper's planar hand (envs/planar_hand): one fixed goal, lift 0.1 m + shift 0.1 m + turn over; kept with its committed results).
  Originally: planar in-hand manipulation (Jacta paper, Appendix C "Evaluation systems", "Planar hand").
  The hand and box are ../shared/upward_hand.xml (the reference model's geometry, sources there); this scene
  adds a light and a floor far below that catches a dropped box.
  Task: lift the box by 0.1 m, shift it 0.1 m sideways and turn it over (pi).
  Dimensions from Table tab:timings (state 14, observation 28, action 4). Finger angles: positive =
  curl up towards the box. Box joint values: world x, world z of the centre (m), angle (rad).
-->
<mujoco model="planar_hand_flip">
  <worldbody>
    <light pos="0 -1.5 1.5" dir="0 1 -1"/>
    <geom name="floor" type="plane" pos="0 0 -0.4" size="2 2 0.1" contype="1" conaffinity="2" rgba="0.8 0.8 0.8 1"/>
  </worldbody>

  <include file="../shared/upward_hand.xml"/>
</mujoco>

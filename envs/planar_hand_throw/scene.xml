<!--
  planar_hand_throw: planar-hand baseline task of the Jacta paper (Appendix C.2.2, "Baseline
  comparison"): throw the box onto a shelf. The hand and box are those of planar_hand
  (../shared/upward_hand.xml: the upward two-finger hand carrying the 0.2 m x 0.3 m box of 0.4 kg). The
  shelf is a ledge to the right, its top level with the palm top (z = 0.05 m), spanning x = 0.85 .. 1.45 m,
  over a drop: the floor is 1 m below the hand, so a box that misses the shelf ends far from the goal. The
  right fingertip reaches x = 0.70 m at most, and the shelf (goal, task.yaml: the box lying on its side
  mid-shelf, centre x = 1.15 m, z = 0.15 m) is beyond any finger's reach: the box has to be thrown or
  flicked there. Its landing angle is left free (a tumbling box may have turned any number of times).
  Box joint values: world x, world z of the box centre (m), angle (rad).
-->
<mujoco model="planar_hand_throw">
  <worldbody>
    <light pos="0.5 -2 1.5" dir="0 1 -0.7"/>
    <geom name="floor" type="plane" pos="0 0 -1.0" size="3 2 0.1" contype="1" conaffinity="2" rgba="0.8 0.8 0.8 1"/>
    <geom name="shelf" type="box" pos="1.15 0 -0.05" size="0.3 0.1 0.1" contype="1" conaffinity="2"
          rgba="0.55 0.45 0.35 1"/>
  </worldbody>

  <include file="../shared/upward_hand.xml"/>
</mujoco>

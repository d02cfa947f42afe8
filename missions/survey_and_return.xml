<?xml version="1.0" encoding="UTF-8"?>
<!-- Two survey legs in front of the dock and home, with a surfacing fallback; saved in BehaviorTree.CPP 4 format with icedock's TreeNodesModel, so Groot2 opens and edits it. -->
<root BTCPP_format="4" main_tree_to_execute="SurveyAndReturn">
  <BehaviorTree ID="SurveyAndReturn">
    <Sequence>
      <Script code="legs := 0"/>
      <SubTree ID="Leg" name="leg_port" _autoremap="true" x="6.06" y="-3.5" z="2.0"/>
      <SubTree ID="Leg" name="leg_starboard" _autoremap="true" x="6.06" y="3.5" z="2.0"/>
      <Fallback>
        <GoToWaypoint name="home" x="5.0" y="0.0" z="2.5" yaw_deg="0.0" frame="dock" timeout_s="90.0"/>
        <Surface name="abort_to_surface"/>
      </Fallback>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Leg">
    <Sequence>
      <GoToWaypoint name="leg" x="{x}" y="{y}" z="{z}" yaw_deg="0.0" frame="dock"/>
      <HoldPosition duration_s="2.0" _skipIf="legs &gt;= 1"/>
      <Script code="legs += 1"/>
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="BackOut">
      <input_port name="distance_m" type="double" default="2.0">how far to back out [m]</input_port>
      <input_port name="speed" type="double" default="0.3">cruise speed along the line of sight [m/s]</input_port>
      <input_port name="tolerance_m" type="double" default="0.1">reached within this distance [m]</input_port>
      <input_port name="tolerance_yaw_deg" type="double" default="2.0">reached within this yaw error [deg]</input_port>
      <input_port name="timeout_s" type="double" default="60.0">FAILURE if not reached by then [s]</input_port>
      <description>Reverse out along the dock axis by distance_m, nose still facing the dock (hold yaw).</description>
    </Action>
    <Action ID="FollowPath">
      <input_port name="waypoints" type="std::vector&lt;std::vector&lt;double&gt;&gt;">[[x, y, z, yaw_deg], ...] [m, m, m, deg]</input_port>
      <input_port name="yaw_mode" type="std::string" default="face_path">face_path: head along the line of sight, then take yaw_deg; hold_yaw: hold yaw_deg all the way</input_port>
      <input_port name="frame" type="std::string" default="nav">nav: NED; dock: x, y in the dock frame (x out of the dock), yaw 0 facing the dock; z is a depth in either frame</input_port>
      <input_port name="speed" type="double" default="0.3">cruise speed along the line of sight [m/s]</input_port>
      <input_port name="tolerance_m" type="double" default="0.1">reached within this distance [m]</input_port>
      <input_port name="tolerance_yaw_deg" type="double" default="2.0">reached within this yaw error [deg]</input_port>
      <input_port name="timeout_s" type="double" default="600.0">FAILURE if not reached by then [s]</input_port>
      <description>Go through a list of waypoints [x, y, z, yaw_deg] in turn; succeed after the last.</description>
    </Action>
    <Action ID="GoToWaypoint">
      <input_port name="x" type="double">north (or dock x) [m]</input_port>
      <input_port name="y" type="double">east (or dock y) [m]</input_port>
      <input_port name="z" type="double">depth [m]</input_port>
      <input_port name="yaw_deg" type="double" default="0.0">heading (in the dock frame: relative to facing the dock) [deg]</input_port>
      <input_port name="roll_deg" type="double" default="0.0">roll [deg]</input_port>
      <input_port name="pitch_deg" type="double" default="0.0">pitch [deg]</input_port>
      <input_port name="yaw_mode" type="std::string" default="face_path">face_path: head along the line of sight, then take yaw_deg; hold_yaw: hold yaw_deg all the way</input_port>
      <input_port name="frame" type="std::string" default="nav">nav: NED; dock: x, y in the dock frame (x out of the dock), yaw 0 facing the dock; z is a depth in either frame</input_port>
      <input_port name="speed" type="double" default="0.3">cruise speed along the line of sight [m/s]</input_port>
      <input_port name="tolerance_m" type="double" default="0.1">reached within this distance [m]</input_port>
      <input_port name="tolerance_yaw_deg" type="double" default="2.0">reached within this yaw error [deg]</input_port>
      <input_port name="timeout_s" type="double" default="120.0">FAILURE if not reached by then [s]</input_port>
      <description>Go to a 6-D waypoint (paper III-A) and succeed when the estimate says it is reached.</description>
    </Action>
    <Action ID="HoldPosition">
      <input_port name="duration_s" type="double">how long to hold [s]</input_port>
      <description>Hold the estimated pose for duration_s, then succeed.</description>
    </Action>
    <Control ID="PipelineSequence">
      <description>Tick children in order every tick, re-ticking the earlier ones (still RUNNING) while a later one runs.</description>
    </Control>
    <Decorator ID="RateController">
      <input_port name="hz" type="double" default="10.0">ticking rate of the child [Hz]</input_port>
      <description>Tick the child at most hz times a second (and every tick while it runs); RUNNING in between.</description>
    </Decorator>
    <Control ID="RecoveryNode">
      <input_port name="number_of_retries" type="int" default="1">recoveries to try</input_port>
      <description>Tick the first child; if it fails tick the second (the recovery) and, if that succeeds, retry the first, up to number_of_retries times.</description>
    </Control>
    <Control ID="RoundRobin">
      <description>Tick one child at a time, moving to the next on failure (wrapping around); succeed when one succeeds, fail when all failed.</description>
    </Control>
    <Action ID="Surface">
      <input_port name="depth_m" type="double" default="0.3">counts as surfaced shallower than this [m]</input_port>
      <input_port name="speed" type="double" default="0.3">cruise speed along the line of sight [m/s]</input_port>
      <input_port name="tolerance_m" type="double" default="0.1">reached within this distance [m]</input_port>
      <input_port name="tolerance_yaw_deg" type="double" default="2.0">reached within this yaw error [deg]</input_port>
      <input_port name="timeout_s" type="double" default="120.0">FAILURE if not reached by then [s]</input_port>
      <description>Rise to the surface where the vehicle is, holding its heading; succeed near the surface.</description>
    </Action>
  </TreeNodesModel>
</root>

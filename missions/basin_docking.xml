<?xml version="1.0" encoding="UTF-8"?>
<!-- basin_docking.yaml as BT.CPP v4 / Groot2 XML (icedock export-xml), with the TreeNodesModel of
     icedock's nodes so Groot2 can open and edit it.  The scenario the mission is written for is
     the root attribute icedock_scenario, which BT.CPP and Groot2 ignore. -->
<root BTCPP_format="4" main_tree_to_execute="BasinDocking" icedock_scenario="basin:docked">
  <BehaviorTree ID="BasinDocking">
    <Sequence>
      <BackOut name="undock" distance_m="3.0"/>
      <GoToWaypoint name="visit" x="6.06" y="3.5" z="1.5" yaw_deg="0.0" frame="dock"/>
      <SubTree ID="DockWithRetries"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="DockWithRetries">
    <Fallback>
      <RecoveryNode number_of_retries="2">
        <SubTree ID="Dock"/>
        <BackOut name="back_out" distance_m="2.5"/>
      </RecoveryNode>
      <Sequence name="give_up">
        <BackOut name="clear_dock" distance_m="2.5"/>
        <GoToWaypoint name="safe_waypoint" x="6.0" y="0.0" z="1.5" yaw_deg="0.0" frame="dock"/>
        <AlwaysFailure/>
      </Sequence>
    </Fallback>
  </BehaviorTree>
  <BehaviorTree ID="Dock">
    <Sequence>
      <GoToWaypoint name="approach" x="4.0" y="0.0" z="2.5" yaw_deg="0.0" frame="dock"/>
      <WaitForDockingCommand/>
      <StartDocking/>
      <ReactiveSequence>
        <DockingConditions>
          <MarkerVisibility acquire_range_m="2.0"/>
          <Glideslope/>
        </DockingConditions>
        <DockingInProgress/>
      </ReactiveSequence>
      <ReactiveSequence>
        <DockingConditions>
          <MarkerVisibility/>
        </DockingConditions>
        <FinishDocking contact_share="0.8"/>
      </ReactiveSequence>
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <SubTree ID="Dock"/>
    <SubTree ID="DockWithRetries"/>
    <Action ID="BackOut">
      <input_port name="distance_m" type="double" default="2.0">how far to back out [m]</input_port>
      <input_port name="speed" type="double" default="0.3">cruise speed along the line of sight [m/s]</input_port>
      <input_port name="tolerance_m" type="double" default="0.1">reached within this distance [m]</input_port>
      <input_port name="tolerance_yaw_deg" type="double" default="2.0">reached within this yaw error [deg]</input_port>
      <input_port name="timeout_s" type="double" default="60.0">FAILURE if not reached by then [s]</input_port>
      <description>Reverse out along the dock axis by distance_m, nose still facing the dock (hold yaw).</description>
    </Action>
    <Action ID="DockContact">
      <output_port name="score" type="double">the score, 0..1</output_port>
      <description>1.0 while the dock-contact sample (the end-stop switch, over the dock's link) says closed.</description>
    </Action>
    <Control ID="DockingConditions">
      <input_port name="threshold" type="double">sum or probability needed (default: all scores 1.0)</input_port>
      <input_port name="mode" type="std::string" default="sum">sum: the scores' sum; probability: their mean</input_port>
      <description>Tick every checker child and combine their scores: SUCCESS at or above the threshold, FAILURE below (the reason in docking_error).</description>
    </Control>
    <Action ID="DockingInProgress">
      <input_port name="finish_distance" type="double">SUCCESS when the nose is this close to the goal (default: StartDocking's) [m]</input_port>
      <input_port name="stuck_time_s" type="double">no progress along the axis for this long while pushing forward: FAILURE stuck (default: StartDocking's) [s]</input_port>
      <input_port name="timeout_s" type="double" default="180.0">FAILURE timeout after this long [s]</input_port>
      <description>Fly the plan: SUCCESS when the nose is within finish_distance of the goal; FAILURE when stuck or out of time.</description>
    </Action>
    <Action ID="FinishDocking">
      <input_port name="surge_force_n" type="double" default="10.0">forward thrust [N]</input_port>
      <input_port name="still_speed" type="double" default="0.02">slower than this counts as not moving [m/s]</input_port>
      <input_port name="still_time_s" type="double" default="3.0">still for this long within completion_distance: COMPLETED [s]</input_port>
      <input_port name="contact_share" type="double" default="0.0">share of the still window's ticks the dock's end-stop switch must read closed (0: the switch is not asked, as in the paper)</input_port>
      <input_port name="completion_distance" type="double">docked within this distance of the goal (default: StartDocking's) [m]</input_port>
      <input_port name="stuck_time_s" type="double">no progress along the axis for this long while pushing forward: FAILURE stuck (default: StartDocking's) [s]</input_port>
      <input_port name="timeout_s" type="double" default="180.0">FAILURE timeout after this long [s]</input_port>
      <description>Push forward into the dock; SUCCESS (COMPLETED) when within completion_distance of the goal and still for still_time_s.</description>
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
    <Action ID="Glideslope">
      <input_port name="half_angle_deg" type="double" default="12.0">half-angle of the cone [deg]</input_port>
      <input_port name="apex_m" type="double" default="0.5">apex behind the docking goal [m]</input_port>
      <input_port name="max_range_m" type="double" default="8.0">the cone ends this far out [m]</input_port>
      <output_port name="score" type="double">the score, 0..1</output_port>
      <description>1.0 when the nose (on the estimate) is inside the virtual cone in front of the dock (paper fig. 3), else 0.0.</description>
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
    <Action ID="MarkerVisibility">
      <input_port name="tag_id" type="int" default="0">the tag to look for (0: the centre tag)</input_port>
      <input_port name="decay" type="double" default="0.1">score lost per frame without the tag [1/frame]</input_port>
      <input_port name="blind_range_m" type="double" default="0.6">nose this close to the docking goal: frames without the tag do not count (too close to decode) [m]</input_port>
      <input_port name="acquire_range_m" type="double" default="0.0">nose further than this from the goal: frames without the tag do not count (turbid water; 0: in view from the start) [m]</input_port>
      <output_port name="score" type="double">the score, 0..1</output_port>
      <description>1.0 when the tag is in the newest camera frame, else it drops by decay for each frame without it.</description>
    </Action>
    <Control ID="PipelineSequence">
      <description>Tick children in order every tick, re-ticking the earlier ones (still RUNNING) while a later one runs.</description>
    </Control>
    <Action ID="ProbabilityScore">
      <input_port name="score" type="double">the score, e.g. "{classifier_p}"</input_port>
      <description>Any score in [0, 1] from the blackboard: the plug-in point for learned detectors.</description>
    </Action>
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
    <Action ID="StartDocking">
      <input_port name="step_size" type="double" default="0.3">forward steps along the axis [m]</input_port>
      <input_port name="approach_distance" type="double" default="3.0">nose to goal along the axis where the approach starts (inside the centre tag's 0.5-6 m) [m]</input_port>
      <input_port name="speed" type="double" default="0.15">cruise speed between plan waypoints [m/s]</input_port>
      <input_port name="tolerance_m" type="double" default="0.05">a plan waypoint is reached within this distance [m]</input_port>
      <input_port name="tolerance_yaw_deg" type="double" default="2.0">and within this heading error [deg]</input_port>
      <input_port name="finish_distance" type="double" default="1.6">nose this close to the goal: FINISHING (inside the funnel, past its mouth at 1.8 m) [m]</input_port>
      <input_port name="completion_distance" type="double" default="0.1">docked within this distance of the goal [m]</input_port>
      <input_port name="stuck_time_s" type="double" default="10.0">no progress along the axis for this long: stuck [s]</input_port>
      <input_port name="progress_m" type="double" default="0.05">progress along the axis that counts as moving [m]</input_port>
      <description>Read the told dock pose and plan the docking trajectory (paper III-B); publish it and the stages' thresholds.</description>
    </Action>
    <Action ID="Surface">
      <input_port name="depth_m" type="double" default="0.3">counts as surfaced shallower than this [m]</input_port>
      <input_port name="speed" type="double" default="0.3">cruise speed along the line of sight [m/s]</input_port>
      <input_port name="tolerance_m" type="double" default="0.1">reached within this distance [m]</input_port>
      <input_port name="tolerance_yaw_deg" type="double" default="2.0">reached within this yaw error [deg]</input_port>
      <input_port name="timeout_s" type="double" default="120.0">FAILURE if not reached by then [s]</input_port>
      <description>Rise to the surface where the vehicle is, holding its heading; succeed near the surface.</description>
    </Action>
    <Action ID="WaitForDockingCommand">
      <input_port name="command" default="{dock_command}">the docking command (true, or an entry nobody wrote: go)</input_port>
      <description>RUNNING until the command entry is true; an entry nobody wrote means go.</description>
    </Action>
  </TreeNodesModel>
</root>

<?xml version='1.0' encoding='UTF-8'?>
<!-- PlotJuggler layout of srbmpc_ros bags (srbmpc_record, ros2 bag record): the signals of
     srbmpc_plot. Topic paths are those of nodes/topics.py; PlotJuggler names JointState
     series /topic/<joint>/effort, DiagnosticArray values /topic/<status name>/<key>,
     and adds roll/pitch/yaw (rad) to every quaternion. /mpc/reference and
     /ground_truth/foot_forces are not published by every version of the stack: PlotJuggler
     then lists their curves as missing. Load: File > Load layout, then the bag (MCAP).
     Check "use header.stamp" in the ROS 2 / MCAP loader to plot in simulated time. -->
<root>
 <tabbed_widget parent="main_window" name="Main Window">
  <Tab tab_name="GRF" containers="1">
   <Container>
    <DockSplitter orientation="-" count="2" sizes="0.500000;0.500000">
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
       <DockArea name="FL GRF (N, world)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/grf/points[0]/effort[0]" color="#1f77b4"/>
         <curve name="/grf/points[0]/effort[1]" color="#ff7f0e"/>
         <curve name="/grf/points[0]/effort[2]" color="#2ca02c"/>
         <curve name="/ground_truth/foot_forces/points[0]/effort[2]" color="#d62728"/>
        </plot>
       </DockArea>
       <DockArea name="FR GRF (N, world)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/grf/points[0]/effort[3]" color="#1f77b4"/>
         <curve name="/grf/points[0]/effort[4]" color="#ff7f0e"/>
         <curve name="/grf/points[0]/effort[5]" color="#2ca02c"/>
         <curve name="/ground_truth/foot_forces/points[0]/effort[5]" color="#d62728"/>
        </plot>
       </DockArea>
     </DockSplitter>
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
       <DockArea name="HL GRF (N, world)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/grf/points[0]/effort[6]" color="#1f77b4"/>
         <curve name="/grf/points[0]/effort[7]" color="#ff7f0e"/>
         <curve name="/grf/points[0]/effort[8]" color="#2ca02c"/>
         <curve name="/ground_truth/foot_forces/points[0]/effort[8]" color="#d62728"/>
        </plot>
       </DockArea>
       <DockArea name="HR GRF (N, world)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/grf/points[0]/effort[9]" color="#1f77b4"/>
         <curve name="/grf/points[0]/effort[10]" color="#ff7f0e"/>
         <curve name="/grf/points[0]/effort[11]" color="#2ca02c"/>
         <curve name="/ground_truth/foot_forces/points[0]/effort[11]" color="#d62728"/>
        </plot>
       </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="Body" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333333">
       <DockArea name="body position (m)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/ground_truth/odom/pose/pose/position/x" color="#1f77b4"/>
         <curve name="/ground_truth/odom/pose/pose/position/y" color="#ff7f0e"/>
         <curve name="/ground_truth/odom/pose/pose/position/z" color="#2ca02c"/>
         <curve name="/mpc/reference/pose/pose/position/x" color="#d62728"/>
         <curve name="/mpc/reference/pose/pose/position/y" color="#9467bd"/>
         <curve name="/mpc/reference/pose/pose/position/z" color="#8c564b"/>
        </plot>
       </DockArea>
       <DockArea name="body orientation (rad)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/ground_truth/odom/pose/pose/orientation/roll" color="#1f77b4"/>
         <curve name="/ground_truth/odom/pose/pose/orientation/pitch" color="#ff7f0e"/>
         <curve name="/ground_truth/odom/pose/pose/orientation/yaw" color="#2ca02c"/>
         <curve name="/mpc/reference/pose/pose/orientation/roll" color="#d62728"/>
         <curve name="/mpc/reference/pose/pose/orientation/pitch" color="#9467bd"/>
         <curve name="/mpc/reference/pose/pose/orientation/yaw" color="#8c564b"/>
        </plot>
       </DockArea>
       <DockArea name="body velocity (m/s, body frame)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/ground_truth/odom/twist/twist/linear/x" color="#1f77b4"/>
         <curve name="/ground_truth/odom/twist/twist/linear/y" color="#ff7f0e"/>
         <curve name="/ground_truth/odom/twist/twist/linear/z" color="#2ca02c"/>
         <curve name="/mpc/reference/twist/twist/linear/x" color="#d62728"/>
         <curve name="/mpc/reference/twist/twist/linear/y" color="#9467bd"/>
         <curve name="/mpc/reference/twist/twist/linear/z" color="#8c564b"/>
        </plot>
       </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="Joint torques" containers="1">
   <Container>
    <DockSplitter orientation="-" count="2" sizes="0.500000;0.500000">
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
       <DockArea name="FL joint torques (N m)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/joint_states/FL_hip_abad/effort" color="#1f77b4"/>
         <curve name="/joint_states/FL_hip_pitch/effort" color="#ff7f0e"/>
         <curve name="/joint_states/FL_knee/effort" color="#2ca02c"/>
         <curve name="/joint_commands/FL_hip_abad/effort" color="#d62728"/>
         <curve name="/joint_commands/FL_hip_pitch/effort" color="#9467bd"/>
         <curve name="/joint_commands/FL_knee/effort" color="#8c564b"/>
        </plot>
       </DockArea>
       <DockArea name="FR joint torques (N m)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/joint_states/FR_hip_abad/effort" color="#1f77b4"/>
         <curve name="/joint_states/FR_hip_pitch/effort" color="#ff7f0e"/>
         <curve name="/joint_states/FR_knee/effort" color="#2ca02c"/>
         <curve name="/joint_commands/FR_hip_abad/effort" color="#d62728"/>
         <curve name="/joint_commands/FR_hip_pitch/effort" color="#9467bd"/>
         <curve name="/joint_commands/FR_knee/effort" color="#8c564b"/>
        </plot>
       </DockArea>
     </DockSplitter>
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
       <DockArea name="HL joint torques (N m)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/joint_states/HL_hip_abad/effort" color="#1f77b4"/>
         <curve name="/joint_states/HL_hip_pitch/effort" color="#ff7f0e"/>
         <curve name="/joint_states/HL_knee/effort" color="#2ca02c"/>
         <curve name="/joint_commands/HL_hip_abad/effort" color="#d62728"/>
         <curve name="/joint_commands/HL_hip_pitch/effort" color="#9467bd"/>
         <curve name="/joint_commands/HL_knee/effort" color="#8c564b"/>
        </plot>
       </DockArea>
       <DockArea name="HR joint torques (N m)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/joint_states/HR_hip_abad/effort" color="#1f77b4"/>
         <curve name="/joint_states/HR_hip_pitch/effort" color="#ff7f0e"/>
         <curve name="/joint_states/HR_knee/effort" color="#2ca02c"/>
         <curve name="/joint_commands/HR_hip_abad/effort" color="#d62728"/>
         <curve name="/joint_commands/HR_hip_pitch/effort" color="#9467bd"/>
         <curve name="/joint_commands/HR_knee/effort" color="#8c564b"/>
        </plot>
       </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="MPC" containers="1">
   <Container>
    <DockSplitter orientation="-" count="2" sizes="0.500000;0.500000">
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
       <DockArea name="MPC solve time (ms)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/mpc/status/mpc_node/tick/solve_ms" color="#1f77b4"/>
        </plot>
       </DockArea>
       <DockArea name="QP status (0 solved, 1/2 fallback, -1 no QP)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/mpc/status/mpc_node/tick/status" color="#1f77b4"/>
        </plot>
       </DockArea>
     </DockSplitter>
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
       <DockArea name="QP iterations">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/mpc/status/mpc_node/tick/iterations" color="#1f77b4"/>
        </plot>
       </DockArea>
       <DockArea name="MPC contact plan: stance now (1/0)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/contact_plan/points[0]/positions[0]" color="#1f77b4"/>
         <curve name="/contact_plan/points[0]/positions[1]" color="#ff7f0e"/>
         <curve name="/contact_plan/points[0]/positions[2]" color="#2ca02c"/>
         <curve name="/contact_plan/points[0]/positions[3]" color="#d62728"/>
        </plot>
       </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="Estimator" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333333">
     <DockSplitter orientation="|" count="3" sizes="0.333333;0.333333;0.333333">
       <DockArea name="estimate vs truth: position x (m)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/state_estimate/pose/pose/position/x" color="#1f77b4"/>
         <curve name="/ground_truth/odom/pose/pose/position/x" color="#ff7f0e"/>
        </plot>
       </DockArea>
       <DockArea name="estimate vs truth: position y (m)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/state_estimate/pose/pose/position/y" color="#1f77b4"/>
         <curve name="/ground_truth/odom/pose/pose/position/y" color="#ff7f0e"/>
        </plot>
       </DockArea>
       <DockArea name="estimate vs truth: position z (m)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/state_estimate/pose/pose/position/z" color="#1f77b4"/>
         <curve name="/ground_truth/odom/pose/pose/position/z" color="#ff7f0e"/>
        </plot>
       </DockArea>
     </DockSplitter>
     <DockSplitter orientation="|" count="3" sizes="0.333333;0.333333;0.333333">
       <DockArea name="estimate vs truth: velocity x (m/s, body)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/state_estimate/twist/twist/linear/x" color="#1f77b4"/>
         <curve name="/ground_truth/odom/twist/twist/linear/x" color="#ff7f0e"/>
        </plot>
       </DockArea>
       <DockArea name="estimate vs truth: velocity y (m/s, body)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/state_estimate/twist/twist/linear/y" color="#1f77b4"/>
         <curve name="/ground_truth/odom/twist/twist/linear/y" color="#ff7f0e"/>
        </plot>
       </DockArea>
       <DockArea name="estimate vs truth: velocity z (m/s, body)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/state_estimate/twist/twist/linear/z" color="#1f77b4"/>
         <curve name="/ground_truth/odom/twist/twist/linear/z" color="#ff7f0e"/>
        </plot>
       </DockArea>
     </DockSplitter>
     <DockSplitter orientation="|" count="3" sizes="0.333333;0.333333;0.333333">
       <DockArea name="estimate vs truth: roll (rad)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/state_estimate/pose/pose/orientation/roll" color="#1f77b4"/>
         <curve name="/ground_truth/odom/pose/pose/orientation/roll" color="#ff7f0e"/>
        </plot>
       </DockArea>
       <DockArea name="estimate vs truth: pitch (rad)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/state_estimate/pose/pose/orientation/pitch" color="#1f77b4"/>
         <curve name="/ground_truth/odom/pose/pose/orientation/pitch" color="#ff7f0e"/>
        </plot>
       </DockArea>
       <DockArea name="estimate vs truth: yaw (rad)">
        <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
         <range left="0" right="1" top="1" bottom="0"/>
         <limitY/>
         <curve name="/state_estimate/pose/pose/orientation/yaw" color="#1f77b4"/>
         <curve name="/ground_truth/odom/pose/pose/orientation/yaw" color="#ff7f0e"/>
        </plot>
       </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
  <plugin ID="DataLoad ROS2 bags"/>
 </Plugins>
 <customMathEquations/>
 <snippets/>
</root>

<launch>
  <!-- ros2 launch eps_ros eps.launch.xml system:=chaplygin_sleigh monitor:=false -->
  <arg name="system" default="suslov"
       description="which config/SYSTEM.yaml to load: suslov, chaplygin_sleigh, caratheodory_sleigh, euler_top, suslov_son, custom"/>
  <arg name="publish_rate" default="100.0" description="eps/state rate [Hz]"/>
  <arg name="real_time_factor" default="1.0" description="sim seconds per wall second"/>
  <arg name="monitor" default="true" description="also start eps_monitor (reversal events on eps/events)"/>
  <arg name="angle_tolerance" default="0.05" description="monitor: 'near a steady half-line' below this angle [rad]"/>
  <arg name="rerun_mode" default="off" description="Rerun mirror of both nodes: off, save, connect, spawn (docs/rerun.md)"/>
  <arg name="rerun_url" default="rerun+http://127.0.0.1:9876/proxy" description="connect/spawn: the viewer's gRPC URL"/>
  <node pkg="eps_ros" exec="simulator" name="eps_simulator" output="screen">
    <param from="$(find-pkg-share eps_ros)/config/$(var system).yaml"/>
    <param name="publish_rate" value="$(var publish_rate)"/>
    <param name="real_time_factor" value="$(var real_time_factor)"/>
    <param name="rerun.mode" value="$(var rerun_mode)"/>
    <param name="rerun.url" value="$(var rerun_url)"/>
  </node>
  <node pkg="eps_ros" exec="monitor" name="eps_monitor" output="screen" if="$(var monitor)">
    <param name="angle_tolerance" value="$(var angle_tolerance)"/>
    <param name="rerun.mode" value="$(var rerun_mode)"/>
    <param name="rerun.url" value="$(var rerun_url)"/>
  </node>
</launch>

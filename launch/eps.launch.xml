<launch>
  <!-- ros2 launch eps_ros eps.launch.xml system:=chaplygin_sleigh monitor:=false -->
  <arg name="system" default="suslov"
       description="which config/SYSTEM.yaml to load: suslov, chaplygin_sleigh, caratheodory_sleigh, euler_top, suslov_son, custom"/>
  <arg name="publish_rate" default="100.0" description="eps/state rate [Hz]"/>
  <arg name="real_time_factor" default="1.0" description="sim seconds per wall second"/>
  <arg name="monitor" default="true" description="also start eps_monitor (reversal events on eps/events)"/>
  <arg name="angle_tolerance" default="0.05" description="monitor: 'near a steady half-line' below this angle [rad]"/>
  <node pkg="eps_ros" exec="simulator" name="eps_simulator" output="screen">
    <param from="$(find-pkg-share eps_ros)/config/$(var system).yaml"/>
    <param name="publish_rate" value="$(var publish_rate)"/>
    <param name="real_time_factor" value="$(var real_time_factor)"/>
  </node>
  <node pkg="eps_ros" exec="monitor" name="eps_monitor" output="screen" if="$(var monitor)">
    <param name="angle_tolerance" value="$(var angle_tolerance)"/>
  </node>
</launch>

<launch>
  <!-- ros2 launch eps_ros eps.launch.xml system:=chaplygin_sleigh -->
  <arg name="system" default="suslov"
       description="which config/SYSTEM.yaml to load: suslov, chaplygin_sleigh, caratheodory_sleigh, euler_top, suslov_son, custom"/>
  <arg name="publish_rate" default="100.0" description="eps/state rate [Hz]"/>
  <arg name="real_time_factor" default="1.0" description="sim seconds per wall second"/>
  <node pkg="eps_ros" exec="simulator" name="eps_simulator" output="screen">
    <param from="$(find-pkg-share eps_ros)/config/$(var system).yaml"/>
    <param name="publish_rate" value="$(var publish_rate)"/>
    <param name="real_time_factor" value="$(var real_time_factor)"/>
  </node>
</launch>

<?xml version="1.0" encoding="UTF-8"?>
<!--
  A Fast DDS profile for ROS 2 clients of knee_sim on rmw_fastrtps_cpp (rclpy, rclcpp,
  the ros2 CLI):  export FASTDDS_DEFAULT_PROFILES_FILE=$PWD/launch_scripts/fastdds_client_profile.xml

  A client process that starts, finds the node's services at once and calls them at
  once (`ros2 param get`, a fresh rclpy tool) can send its first request before the
  node's DDS stack (rustdds 0.15) has matched the client's new request writer; rustdds
  drops the sample, and the ACKNACK it sends on matching (bitmap base 1) makes Fast DDS
  restart its writer's periodic heartbeat, 3 s by default, instead of sending again. With this profile the client's writers send that heartbeat every
  0.1 s, so such a first reply comes about 0.1 s late instead of 3 s. It changes nothing
  else (the writers' ROS QoS still comes from the client's code).
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <data_writer profile_name="knee_sim_client_writers" is_default_profile="true">
      <times>
        <heartbeat_period><sec>0</sec><nanosec>100000000</nanosec></heartbeat_period>
      </times>
    </data_writer>
  </profiles>
</dds>

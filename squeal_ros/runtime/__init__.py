"""Runtime cores: what the nodes decide, without ROS, shared by the nodes and the offline tools."""

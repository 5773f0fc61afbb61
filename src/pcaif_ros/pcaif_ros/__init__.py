"""pcaif_ros: the ROS 2 plumbing the four nodes of the PC-RNN / active-inference graph and the bag
tools share: topic table, QoS, message <-> numpy conversion with validation, exact-stamp join,
episode bookkeeping and status events, parameter declaration, the lockstep executor and the node
base classes. ``topics`` and ``episodes`` have no ROS import."""

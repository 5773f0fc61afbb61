"""pcaif_graph: what the four nodes of the PC-RNN / active-inference graph share (topic table,
QoS, message <-> numpy conversion with validation, exact-stamp join, episode bookkeeping,
parameter declaration) and the ``pcaif graph`` launcher. ``topics`` has no ROS import."""

"""pcaif_graph: the graph runner: the ``pcaif graph`` commands (the launcher of the four nodes and
the recorder, the runner's client node, experiments through the graph and from their bags) and the
ros2 CLI stand-ins of ``scripts/ros2``. What the nodes share is in ``pcaif_ros``."""

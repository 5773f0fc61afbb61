import sys

from pcaif_graph.ros2cli import main

sys.exit(main())

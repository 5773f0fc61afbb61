import sys

from pcaif_ros2cli import main

sys.exit(main())

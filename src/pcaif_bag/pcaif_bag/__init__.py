"""rosbag2 bags of the pcaif graph: the recorder node, replay, inspection, export, demonstrations.

Bags are plain rosbag2 directories (metadata.yaml + MCAP or sqlite3), written and read with
``rosbags``; ``ros2 bag``, Foxglove and PlotJuggler open them as any other bag.
"""

__version__ = "0.1.0"

"""pcaif_viz: the live view of the graph, every topic served to the Foxglove app over the Foxglove
WebSocket protocol (the ``bridge`` node, ``pcaif viz``); see docs/liveview.md."""

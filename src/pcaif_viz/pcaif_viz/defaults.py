"""Where the live view serves unless asked otherwise (the one source of these defaults: the bridge
node, ``pcaif viz`` and ``pcaif graph run --foxglove``)."""

DEFAULT_PORT = 8765  # the Foxglove app's default for a "Foxglove WebSocket" connection
DEFAULT_HOST = "127.0.0.1"  # this machine only; another address only when asked (--foxglove-host)

"""meshcat's modules, imported once with the warning its server module raises silenced."""

import warnings

import umsgpack

with warnings.catch_warnings():
    # meshcat 0.3's server module imports zmq.eventloop.ioloop, deprecated since pyzmq 17
    warnings.filterwarnings("ignore", message="zmq.eventloop.ioloop", category=DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    import meshcat.transformations as mtf
    from meshcat.animation import Animation
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import ZMQWebSocketBridge
    from meshcat.visualizer import ViewerWindow

__all__ = [
    "meshcat",
    "mg",
    "mtf",
    "Animation",
    "SceneTree",
    "ZMQWebSocketBridge",
    "ViewerWindow",
    "umsgpack",
]

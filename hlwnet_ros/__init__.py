"""hlwnet_ros: MS-ATCNN resource and mobility management for hybrid LiFi/WiFi networks.

The pure core (``scenario``, ``physics``, ``mobility``, ``policies``, ``learning``,
``engine``) imports neither ROS nor torch; the node graph (``middleware``, ``nodes``,
``graph``, ``bags``) sits on top of it.
"""

__version__ = '0.1.0'

"""Seeing a run: the AP palette, the marker scene, its Foxglove live server and top views.

* :mod:`.palette` - one identity colour per AP (markers and ``hlwnet plot`` alike);
* :mod:`.markers` - ``visualization_msgs/MarkerArray`` and ``geometry_msgs/PoseArray`` of
  one frame, from the room, the UEs' positions and hosts, lost agents and handovers;
* :mod:`.lost_agents` - which UE agents went silent (the rule room_sim declares them by);
* :mod:`.foxglove_server` - the graph's topics served over Foxglove's WebSocket protocol;
* :mod:`.marker_frames` - top-view PNGs drawn from a bag's ``/hlwnet/markers``.
"""

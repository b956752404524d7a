"""Recording runs to rosbag2-format bags (MCAP), and reading, checking and replaying them.

A bag is a folder ``bags/NAME/`` holding ``metadata.yaml`` (rosbag2 version 9) and
``NAME_0.mcap`` (profile ``ros2``, ``ros2msg`` schemas from ``msg_schemas/``, ``cdr``
messages, log time = simulation time, chunked). ``ros2 bag info/play``, rosbags, the
``mcap``/``mcap_ros2`` Python readers and Foxglove/Lichtblick open it (docs/bags.md).

Modules: :mod:`.writer` (:class:`~.writer.BagRecorder`, what the recorder node calls),
:mod:`.reader`, :mod:`.info`, :mod:`.recover`, :mod:`.loss` (sequence gaps),
:mod:`.offline_metrics` (``hlwnet replay --check``), :mod:`.replay`, :mod:`.plots`.
Nothing here is imported by the pure core.
"""

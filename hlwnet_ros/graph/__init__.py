"""Running the node graph: the contract, process launching, the orchestrator, conformance.

* :mod:`.contract` - which node offers which topics and services (types, QoS);
* :mod:`.launcher` - starting node processes, their logs, stopping them;
* :mod:`.orchestrator` - ``hlwnet run``;
* :mod:`.compose` - every node in one process (``--compose``);
* :mod:`.conformance` - ``hlwnet check graph``.
"""

"""Waiting for the graph: shared by both backends' ``Node`` classes."""

import time

from hlwnet_ros.middleware.names import fully_qualified_node_name


class GraphWaitMixin:
    """``wait_for`` and ``wait_for_graph`` on top of a node's graph queries.

    The node provides ``count_publishers``, ``count_subscribers``, ``count_services``,
    ``get_node_names_and_namespaces`` and ``_spin_once(timeout_sec)``.
    """

    def wait_for(self, predicate, timeout_sec, poll_sec=0.01) -> bool:
        """Spin until ``predicate()`` is true or ``timeout_sec`` passes; return the verdict."""
        deadline = time.monotonic() + timeout_sec
        while not predicate():
            if time.monotonic() >= deadline:
                return False
            self._spin_once(poll_sec)
        return True

    def missing_from_graph(self, *, nodes=(), publishers=None, subscribers=None, services=()):
        """The expectations the graph does not meet yet, as readable strings."""
        have = {fully_qualified_node_name(ns, name)
                for name, ns in self.get_node_names_and_namespaces()}
        out = [f'node {n}' for n in nodes if n not in have]
        for topic, want in (publishers or {}).items():
            got = self.count_publishers(topic)
            if got < want:
                out.append(f'{want} publisher(s) on {topic} (have {got})')
        for topic, want in (subscribers or {}).items():
            got = self.count_subscribers(topic)
            if got < want:
                out.append(f'{want} subscriber(s) on {topic} (have {got})')
        out += [f'service {s}' for s in services if self.count_services(s) < 1]
        return out

    def wait_for_graph(self, *, nodes=(), publishers=None, subscribers=None, services=(),
                       timeout_sec=30.0):
        """Spin until the graph holds the expected nodes and endpoints.

        Args:
            nodes: fully qualified node names that must exist (e.g. ``'/ap_3'``).
            publishers: ``{topic: minimum number of writers}``.
            subscribers: ``{topic: minimum number of readers}``.
            services: service names that must have a server.
            timeout_sec: give up after this long.

        Returns:
            The unmet expectations (empty when everything is there).
        """
        expect = dict(nodes=nodes, publishers=publishers, subscribers=subscribers,
                      services=services)
        self.wait_for(lambda: not self.missing_from_graph(**expect), timeout_sec, 0.05)
        return self.missing_from_graph(**expect)

"""Benchmarks: one module per ``hlwnet bench TARGET``, each with ``run(quick) -> rows``.

A row is ``{'name', 'ues', 'median_us', 'min_us', 'max_us', ...}``.
"""

#: target name -> module implementing ``run(quick: bool) -> list[dict]``
TARGETS = {
    'gt': 'hlwnet_ros.bench.gt',
    'sss': 'hlwnet_ros.bench.sss',
    'engine': 'hlwnet_ros.bench.engine',
    'atcnn': 'hlwnet_ros.bench.atcnn',
    'msnn': 'hlwnet_ros.bench.msnn',
    'graph': 'hlwnet_ros.bench.graph',
    'middleware': 'hlwnet_ros.middleware.benchmarks',
    'bag': 'hlwnet_ros.bags.bench',
}

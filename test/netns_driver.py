"""Run one graph with its UE agents in a second network namespace (test_graph_netns.py).

Started by the test inside namespace A (``ip netns exec A python test/netns_driver.py``,
with ``HLWNET_DDS_PEERS`` and ``HLWNET_DDS_INTERFACE`` for A's address): the orchestrator,
room_sim, the APs and the recorder run here, each UE agent is started through
``ip netns exec B`` with B's interface. Writes the run's folder (``summary.json``) and
``driver.json`` (the exit code, the message and the agents' commands).
"""

import argparse
import json
import sys
from pathlib import Path

from hlwnet_ros.bench.graph import placeholder_msnn
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
from hlwnet_ros.scenario import PRESETS


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True)
    parser.add_argument('--netns-b', required=True, help='namespace of the UE agents')
    parser.add_argument('--address-b', required=True, help="the agents' interface address")
    parser.add_argument('--profile-b', help="rclpy: the agents' Fast DDS profile (B's address)")
    parser.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'))
    parser.add_argument('--ues', type=int, default=4)
    parser.add_argument('--duration', type=float, default=2.0)
    parser.add_argument('--seed', type=int, default=5)
    args = parser.parse_args(argv)
    out = Path(args.out)
    msnn = placeholder_msnn(out.parent / 'msnn', PRESETS['ji2024'])
    cfg = RunConfig(policy='ms-atcnn', ues=args.ues, speed_mps=3.0, duration_s=args.duration,
                    seed=args.seed, policy_options={'msnn_models': str(msnn)})
    agents = []

    def into_b(procs):
        for p in procs:
            if p.executable == 'ue_agent':
                # the inherited CYCLONEDDS_URI names A's interface: B's agents make their own
                own = [f'FASTRTPS_DEFAULT_PROFILES_FILE={args.profile_b}'] \
                    if args.profile_b else []
                p.command = ['ip', 'netns', 'exec', args.netns_b, 'env', '-u',
                             'CYCLONEDDS_URI', f'HLWNET_DDS_INTERFACE={args.address_b}',
                             *own, *p.command]
                agents.append(p.command)
    outcome = run_graph(cfg, RunOptions(out_dir=str(out / 'run'), mode=args.mode,
                                        step_timeout_s=20.0, adjust_processes=into_b),
                        log=lambda text: None)
    (out / 'driver.json').write_text(json.dumps({
        'exit_code': outcome.exit_code, 'message': outcome.message, 'agents': agents,
        'config': cfg.to_dict()}, default=str))
    return 0


if __name__ == '__main__':
    sys.exit(main())

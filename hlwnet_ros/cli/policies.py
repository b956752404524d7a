"""``hlwnet policies``: list the load-balancing policies, their schedule kind and summary."""

import textwrap

#: How each schedule kind is explained in the listing.
SCHEDULE_NOTES = {
    'network': 'network: needs --interval',
    'user': 'user: schedule-driven',
}


def add_parser(subparsers):
    """Register ``policies``."""
    p = subparsers.add_parser(
        'policies', help='list the load-balancing policies (names for --policy)',
        description='List every registered load-balancing policy with its schedule kind: '
                    'network-centric policies decide for all UEs every --interval seconds '
                    '(required); user-centric ones set each UE\'s own update interval '
                    '(--interval is rejected).')
    p.set_defaults(func=run)


def run(args) -> int:
    """Print one line per policy: name, schedule kind, summary."""
    from hlwnet_ros.policies.registry import get_policy_class, policy_names, policy_summary
    rows = []
    for name in policy_names():
        schedule = get_policy_class(name).schedule
        rows.append((name, SCHEDULE_NOTES.get(schedule, schedule), policy_summary(name)))
    name_w = max(len(r[0]) for r in rows)
    kind_w = max(len(r[1]) for r in rows)
    indent = ' ' * (name_w + kind_w + 4)
    for name, kind, summary in rows:
        head = f'{name:<{name_w}}  {kind:<{kind_w}}  '
        print(textwrap.fill(summary, width=99, initial_indent=head, subsequent_indent=indent))
    return 0

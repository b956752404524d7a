"""``hlwnet scenario list|show``: the scenario presets and every field of a scenario."""

import argparse
import dataclasses
import json
import sys
import textwrap

SHOW_FORMATS = ('text', 'yaml', 'json')
DOC_INDENT = ' ' * 4
DOC_WIDTH = 95  # characters per wrapped docstring line


def add_parser(subparsers):
    """Register ``scenario`` with its ``list`` and ``show`` actions."""
    p = subparsers.add_parser(
        'scenario', help='list the scenario presets or show every field of one',
        description=textwrap.fill(
            'Scenarios fix the room, the access points, the channel models, the traffic '
            'model and the load-balancing constants. `list` names the presets; `show` '
            'prints every field with its value, allowed range and meaning, for a preset '
            'or a YAML file, after any --set overrides.', width=79),
        epilog='examples:\n'
               '  hlwnet scenario list\n'
               '  hlwnet scenario show paper\n'
               '  hlwnet scenario show ji2024 --set lifi_capacity=paper --set step_s=0.001\n'
               '  hlwnet scenario show ji2024 --format yaml > my.yaml\n'
               '  hlwnet scenario show my.yaml',
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=lambda args: _usage(p))
    actions = p.add_subparsers(dest='action', metavar='ACTION', title='actions')

    lst = actions.add_parser('list', help='name the presets with a one-line summary each',
                             description='Name every scenario preset with a summary.')
    lst.set_defaults(func=run_list)

    show = actions.add_parser(
        'show', help='print every field of a preset or YAML file',
        description='Print every scenario field with its value, its allowed range or '
                    'choices and its docstring. Fields that differ from the ji2024 preset '
                    'are marked with the ji2024 value.')
    show.add_argument('scenario', metavar='NAME|FILE',
                      help='a preset name (see `hlwnet scenario list`) or a YAML file of '
                           'field: value pairs (optionally `base: PRESET`)')
    show.add_argument('--set', dest='overrides', action='append', default=[],
                      metavar='FIELD=VALUE',
                      help='override one field (repeatable), e.g. --set step_s=0.001')
    show.add_argument('--format', choices=SHOW_FORMATS, default='text',
                      help='text (default, with ranges and docs), or yaml / json (values '
                           'only; the yaml output loads back with `show FILE`)')
    show.set_defaults(func=run_show)


def _usage(parser) -> int:
    parser.print_help(sys.stderr)
    return 2


def run_list(args) -> int:
    """Print the presets, one per line, with their summary."""
    from hlwnet_ros.scenario import PRESETS
    from hlwnet_ros.scenario.presets import PRESET_SUMMARIES

    width = max(len(name) for name in PRESETS)
    for name in PRESETS:
        print(f'{name:<{width}}  {PRESET_SUMMARIES.get(name, "")}')
    return 0


def run_show(args) -> int:
    """Print every field of the chosen scenario (after overrides)."""
    from hlwnet_ros.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    if args.format == 'json':
        print(json.dumps(scenario.to_dict(), indent=2))
    elif args.format == 'yaml':
        import yaml

        print(yaml.safe_dump(scenario.to_dict(), sort_keys=False), end='')
    else:
        print(format_scenario(scenario))
    return 0


def format_scenario(scenario) -> str:
    """Human-readable listing: a header, then per field its value, range and docstring."""
    from hlwnet_ros.scenario import PRESETS, allowed_values, field_docs

    reference = PRESETS['ji2024']
    docs = field_docs()
    lines = [f'scenario {scenario.name}: {scenario.n_lifi} LiFi APs + 1 WiFi AP, '
             f'physics hash {scenario.physics_hash()}', '']
    for f in dataclasses.fields(scenario):
        value = getattr(scenario, f.name)
        line = f'{f.name} = {value!r}    allowed: {allowed_values(f.name)}'
        default = getattr(reference, f.name)
        if f.name != 'name' and value != default:
            line += f'    (ji2024: {default!r})'
        lines.append(line)
        doc = docs.get(f.name, '')
        if doc:
            lines.extend(textwrap.wrap(doc, DOC_WIDTH, initial_indent=DOC_INDENT,
                                       subsequent_indent=DOC_INDENT))
    return '\n'.join(lines)

"""The hlwnet_msgs interface package: valid for rosidl, complete, and fit for recording."""

import re
import xml.etree.ElementTree as ET

import pytest

from hlwnet_ros.middleware.msg_types import (PACKAGE, TypeRegistry, dds_type_name, normalize,
                                             schema_dir, split_srv)
from hlwnet_ros.middleware.validation import SIZE_RULES

# rosidl_adapter's rules for field and constant names.
FIELD_NAME = re.compile(r'(?!.*__)(?!.*_$)[a-z][a-z0-9_]*')
CONSTANT_NAME = re.compile(r'[A-Z]([A-Z0-9_]?[A-Z0-9]+)*')
HANDOVER_LEGS = ('request_sent', 'ap_received', 'ap_committed', 'response_received',
                 'old_ap_released')


@pytest.fixture(scope='module')
def folder(repo_root):
    """The msg_schemas folder of the checkout."""
    return repo_root / 'msg_schemas'


@pytest.fixture(scope='module')
def reg(folder):
    """A registry built from that folder."""
    return TypeRegistry(folder)


def test_schema_dir_finds_the_interface_package(folder):
    """The run-time lookup finds the .msg files of this checkout."""
    assert schema_dir().resolve() == folder.resolve()


def test_package_xml_is_an_ament_cmake_interface_package(folder):
    """package.xml declares hlwnet_msgs as a rosidl interface package built by ament_cmake."""
    root = ET.parse(folder / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == PACKAGE
    assert root.findtext('export/build_type') == 'ament_cmake'
    assert root.findtext('member_of_group') == 'rosidl_interface_packages'
    buildtools = {e.text for e in root.findall('buildtool_depend')}
    assert {'ament_cmake', 'rosidl_default_generators'} <= buildtools
    assert 'rosidl_default_runtime' in {e.text for e in root.findall('exec_depend')}
    assert 'builtin_interfaces' in {e.text for e in root.findall('depend')}


def test_cmakelists_lists_exactly_the_interface_files(folder):
    """rosidl_generate_interfaces gets every msg/srv file and no other."""
    text = (folder / 'CMakeLists.txt').read_text()
    assert re.search(r'project\(\s*hlwnet_msgs\s*\)', text)
    assert 'rosidl_generate_interfaces(${PROJECT_NAME}' in text
    assert 'ament_package()' in text
    listed = set(re.findall(r'"((?:msg|srv)/\w+\.(?:msg|srv))"', text))
    on_disk = {p.relative_to(folder).as_posix() for p in folder.glob('msg/*.msg')}
    on_disk |= {p.relative_to(folder).as_posix() for p in folder.glob('srv/*.srv')}
    assert listed == on_disk


def test_every_graph_concept_has_a_type(reg):
    """The issue's message list: channel state ... metrics, and the three services."""
    expected = {'ChannelState', 'NetworkSnapshot', 'UeFeedback', 'ApState', 'StepDone',
                'Metrics', 'HandoverEvent', 'Topology', 'StepThroughput', 'HostAssignment'}
    assert expected <= {n.rsplit('/', 1)[1] for n in reg.messages}
    assert {'AdmitHandover', 'ReleaseHandover', 'GetUpdateInterval'} == \
        {n.rsplit('/', 1)[1] for n in reg.services}


def _project_types(reg):
    return reg.messages + [s + p for s in reg.services for p in ('_Request', '_Response')]


def test_names_follow_rosidl_rules(reg):
    """Field names are lower_snake, constants UPPER_SNAKE (rosidl rejects anything else)."""
    for typename in _project_types(reg):
        for name, _ in reg.fields(typename):
            assert FIELD_NAME.fullmatch(name), (typename, name)
        for name, _ in reg.constants(typename):
            assert CONSTANT_NAME.fullmatch(name), (typename, name)


def test_schema_files_are_ascii(folder):
    """The schema files are ASCII, so rosidl reads them as text in any locale."""
    for path in list(folder.glob('msg/*.msg')) + list(folder.glob('srv/*.srv')):
        path.read_bytes().decode('ascii')


def test_every_message_starts_with_a_sequence_number(reg):
    """Recording detects loss by seq gaps: every message, request and response has it first."""
    for typename in _project_types(reg):
        name, ftype = reg.fields(typename)[0]
        assert (name, ftype.kind, ftype.name, ftype.array) == ('seq', 'prim', 'uint64', ''), \
            typename


def test_handover_messages_carry_id_and_leg_stamps(reg):
    """Each handover leg has a Time stamp, and every handover message the handover id."""
    event = dict(reg.fields('hlwnet_msgs/msg/HandoverEvent'))
    for leg in HANDOVER_LEGS:
        assert event[leg].name == 'builtin_interfaces/msg/Time'
    legs_in_srv = []
    for srv in ('AdmitHandover', 'ReleaseHandover'):
        for part in ('_Request', '_Response'):
            fields = dict(reg.fields(f'hlwnet_msgs/srv/{srv}{part}'))
            assert fields['handover_id'].name == 'uint64'
            legs_in_srv += [leg for leg in HANDOVER_LEGS if leg in fields]
    assert sorted(legs_in_srv) == sorted(set(HANDOVER_LEGS) - {'response_received'})


def test_size_rules_name_real_fields(reg):
    """The validation size rules refer to existing array and size fields."""
    for typename, rules in SIZE_RULES.items():
        fields = dict(reg.fields(typename))
        for array, dims in rules.items():
            assert fields[array].array == 'seq'
            for dim in dims:
                assert isinstance(dim, int) or fields[dim].kind == 'prim'


def test_node_facing_messages_carry_their_sizes(reg):
    """Every message with a variable array names the size to check it against."""
    for typename in reg.messages:
        seqs = [n for n, ft in reg.fields(typename) if ft.array == 'seq' and ft.kind == 'prim']
        if typename.endswith('/Ping'):
            continue  # free-size probe payload
        if seqs:
            assert set(seqs) == set(SIZE_RULES[typename]), typename


def test_topics_table_covers_every_type(folder, reg):
    """TOPICS.md documents every message and service type."""
    text = (folder / 'TOPICS.md').read_text()
    for name in reg.messages + reg.services:
        assert name in text, name
    assert 'rosgraph_msgs/msg/Clock' in text


def test_service_types_match_rosidl_hashes(tmp_path):
    """Service hashes follow rosidl: request, response, event and the service itself.

    Reference values: rosapi_msgs/srv/GetROSVersion as generated by rosidl (Jazzy).
    """
    (tmp_path / 'srv').mkdir()
    (tmp_path / 'srv' / 'GetROSVersion.srv').write_text('---\nuint8 version\nstring distro\n')
    import hlwnet_ros.middleware.msg_types as mt
    old = mt.PACKAGE
    mt.PACKAGE = 'rosapi_msgs'
    try:
        reg = TypeRegistry(tmp_path)
    finally:
        mt.PACKAGE = old
    base = 'rosapi_msgs/srv/GetROSVersion'
    assert reg.type_hash(base + '_Request').startswith('RIHS01_1a13df77c875bedd')
    assert reg.type_hash(base + '_Response').startswith('RIHS01_9ea00d29695d4c83')
    assert reg.type_hash(base + '_Event').startswith('RIHS01_3817da3587a7f759')
    assert reg.type_hash(base).startswith('RIHS01_526058384b92d9d5')


def test_standard_type_hashes_are_the_ros_ones(reg):
    """Hashes come from the Jazzy definitions (values captured from real ROS installs)."""
    assert reg.type_hash('std_msgs/msg/String').startswith('RIHS01_df668c740482bbd4')
    assert reg.type_hash('builtin_interfaces/msg/Time').startswith('RIHS01_b106235e25a4c5ed')
    # char[16] hashes as uint8[16], as rosidl does (rosbags 0.11.9 gets this one wrong)
    assert reg.type_hash('service_msgs/msg/ServiceEventInfo').startswith(
        'RIHS01_41bcbbe07a75c9b5')


def test_hashes_agree_with_rosbags_without_char_fields(reg):
    """For types without char fields our hash and rosbags' are the same computation."""
    for typename in _project_types(reg) + ['rosgraph_msgs/msg/Clock']:
        assert reg.type_hash(typename) == reg.typestore.hash_rihs01(typename), typename


def test_names_are_mangled_like_rmw():
    """DDS type names as rosidl_typesupport emits them."""
    assert dds_type_name('hlwnet_msgs/msg/ChannelState') == \
        'hlwnet_msgs::msg::dds_::ChannelState_'
    assert dds_type_name('hlwnet_msgs/srv/AdmitHandover_Request') == \
        'hlwnet_msgs::srv::dds_::AdmitHandover_Request_'
    assert normalize('hlwnet_msgs/Ping') == 'hlwnet_msgs/msg/Ping'
    assert normalize('hlwnet_msgs/AdmitHandover', 'srv') == 'hlwnet_msgs/srv/AdmitHandover'


def test_split_srv_needs_one_separator():
    """A .srv has exactly one --- line."""
    assert split_srv('int32 a\n---\nint32 b\n') == ('int32 a\n', 'int32 b\n')
    from hlwnet_ros.errors import HlwnetError
    with pytest.raises(HlwnetError):
        split_srv('int32 a\n')


def test_message_classes_behave_like_ros_messages(reg):
    """Keyword construction with ROS defaults, constants, numpy arrays, equality."""
    ap_state = reg.message_class('hlwnet_msgs/msg/ApState')
    msg = ap_state(ap_id=3, attached_ues=[1, 2], time_share=[0.5, 0.5])
    assert msg.ap_type == 0 and msg.stamp.sec == 0 and ap_state.AP_TYPE_IV == 4
    assert msg.attached_ues.dtype.str == '<i4' and msg.time_share.dtype.str == '<f8'
    assert msg == ap_state(ap_id=3, attached_ues=[1, 2], time_share=[0.5, 0.5])
    assert msg != ap_state(ap_id=4)
    with pytest.raises(TypeError):
        ap_state(no_such_field=1)
    assert ap_state.get_fields_and_field_types()['time_share'] == 'sequence<double>'

"""Is a finalised MCAP file the one its writer wrote? Its CRCs, checked, and where not.

An MCAP file written by :class:`~.writer.BagRecorder` carries three kinds of CRC32 (MCAP
spec): one per chunk over its uncompressed records, one over the whole data section (in
the DataEnd record; ``mcap``'s writer leaves it 0 unless asked, and bags written before
this check have 0) and one over the summary section (the schemas, channels, statistics and
indexes the readers use) and the footer. :func:`find_damage` checks the summary and data
CRCs, which is one pass of ``zlib.crc32`` over the file; where the data CRC fails or is
absent it walks the data section and checks every chunk, so the damage is named: ``chunk 3
of 31 (bytes 10240-14336)``. :class:`~.reader.BagReader` calls it on every open.
"""

import io
import mmap
import struct
import zlib
from dataclasses import dataclass

MAGIC = b'\x89MCAP0\r\n'
_HEAD = struct.Struct('<BQ')
_FOOTER = struct.Struct('<BQQQI')  # opcode, length 20, summary start, offsets start, crc
_DATA_END = struct.Struct('<BQI')  # opcode, length 4, data section crc
OP_CHUNK, OP_DATA_END, OP_FOOTER = 0x06, 0x0F, 0x02


@dataclass(frozen=True)
class Damage:
    """One altered or unreadable part of a file."""

    part: str
    """Where: ``chunk 3 of 31 (bytes 10240-14336)``, ``summary section``, ..."""
    reason: str

    def __str__(self):
        return f'{self.part}: {self.reason}'


@dataclass
class Check:
    """What :func:`find_damage` looked at and found."""

    damage: list
    chunks: int = 0
    """Chunks walked (0 when the data CRC matched and the walk was not asked for)."""
    data_crc: str = 'absent'
    """``ok``, ``bad`` or ``absent`` (written as 0)."""
    summary_crc: str = 'absent'

    def describe(self) -> str:
        """One line: what holds, or the damage."""
        if self.damage:
            return '; '.join(str(d) for d in self.damage)
        walked = f'{self.chunks} chunk CRCs match' if self.chunks else 'chunks not walked'
        return f'data section CRC {self.data_crc}, summary CRC {self.summary_crc}, {walked}'


def find_damage(path, every_chunk=False) -> Check:
    """Check the CRCs of the finalised MCAP file at ``path`` (see the module docstring).

    Args:
        path: the ``.mcap`` file.
        every_chunk: decompress and check every chunk even when the data CRC matches.
    """
    with open(path, 'rb') as fh:
        if fh.seek(0, 2) == 0:
            return Check([Damage('file', 'empty')])
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            return check_bytes(data, every_chunk)


def check_bytes(data, every_chunk=False) -> Check:
    """:func:`find_damage` of the file's bytes (``bytes`` or an mmap)."""
    size = len(data)
    footer_at = size - len(MAGIC) - _FOOTER.size
    if footer_at < len(MAGIC) or data[:len(MAGIC)] != MAGIC or data[size - len(MAGIC):] != MAGIC:
        return Check([Damage('file', 'no MCAP magic at its start and end (not an MCAP file, '
                                     'or not finalised)')])
    opcode, length, summary_start, offsets_start, summary_crc = _FOOTER.unpack_from(
        data, footer_at)
    if opcode != OP_FOOTER or length != 20 or not (
            _DATA_END.size + len(MAGIC) <= summary_start <= footer_at):
        return Check([Damage('footer', 'unreadable (its record or summary offset is altered)')])
    check = Check([])
    with memoryview(data) as view:
        if summary_crc:
            crc = zlib.crc32(view[summary_start:footer_at + _FOOTER.size - 4])
            check.summary_crc = 'ok' if crc == summary_crc else 'bad'
            if crc != summary_crc:
                check.damage.append(Damage(
                    f'summary section (bytes {summary_start}-{footer_at})',
                    'CRC mismatch: the schema, channel, statistics or index records there '
                    'were altered'))
        data_end_at = summary_start - _DATA_END.size
        opcode, length, data_crc = _DATA_END.unpack_from(data, data_end_at)
        if opcode != OP_DATA_END or length != 4:
            check.damage.append(Damage(f'byte {data_end_at}', 'no DataEnd record before the '
                                                              'summary section'))
            return check
        if data_crc:
            check.data_crc = 'ok' if zlib.crc32(view[:data_end_at]) == data_crc else 'bad'
    if check.data_crc != 'ok' or every_chunk:
        _walk(data, data_end_at, check)
    return check


def _walk(data, end, check):
    """Check each chunk of the data section ``data[8:end]``; name the damaged ones."""
    chunks, broken, pos = [], [], len(MAGIC)
    while pos < end:
        if pos + _HEAD.size > end:
            broken.append(Damage(f'byte {pos}', 'a record header is cut off'))
            break
        opcode, length = _HEAD.unpack_from(data, pos)
        stop = pos + _HEAD.size + length
        if stop > end:
            broken.append(Damage(f'record at byte {pos}', f'its length ({length}) runs past '
                                                          'the data section: altered'))
            break
        if opcode == OP_CHUNK:
            chunks.append((pos, stop, chunk_problem(data[pos + _HEAD.size:stop])))
        pos = stop
    check.chunks = len(chunks)
    bad = [Damage(f'chunk {i} of {len(chunks)} (bytes {a}-{b})', why)
           for i, (a, b, why) in enumerate(chunks, 1) if why]
    check.damage.extend(bad + broken)
    if check.data_crc == 'bad' and not bad and not broken:
        check.damage.append(Damage('data section', 'CRC mismatch outside the chunks (a '
                                                   'message index, metadata record or the '
                                                   'header was altered)'))


def chunk_problem(body) -> str:
    """Why the chunk record ``body`` (after opcode and length) is bad, or ``''``."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk
    from mcap.stream_reader import get_chunk_data_stream
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(bytes(body))))
    except Exception as exc:  # noqa: BLE001 - any parse failure is damage
        return f'unreadable chunk header ({type(exc).__name__})'
    if not chunk.uncompressed_crc:
        return ''  # written without a CRC: nothing to check against
    try:
        get_chunk_data_stream(chunk, validate_crc=True)
    except Exception as exc:  # noqa: BLE001 - CRC mismatch or undecompressible
        if 'crc' in str(exc).lower():
            return 'CRC mismatch: its records were altered'
        return f'cannot decompress its {chunk.compression} data ({type(exc).__name__})'
    return ''

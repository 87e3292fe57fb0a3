"""Adding many messages to an ``mcap.writer.Writer`` fast, with the bytes it would write."""

from __future__ import annotations

import io
import struct
from typing import Any, Sequence

import numpy as np

from mcap.writer import Writer

#: Use the fast equivalent of ``Writer.add_message`` when the installed mcap allows it.
#: (tests/test_mcap.py checks that both paths give byte-identical files.)
FAST_ADD = True

_MESSAGE_OPCODE = 0x05
_MESSAGE_HEADER = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish
_MESSAGE_FIXED = 2 + 4 + 8 + 8  # record body bytes before the data


_FAST_INDEX_CLASS: Any = None


def _fast_message_index_class(message_index: Any, record_builder: Any) -> Any:
    """A ``MessageIndex`` subclass writing the same bytes with one pack instead of two a record."""
    global _FAST_INDEX_CLASS
    if _FAST_INDEX_CLASS is None:
        from mcap.opcode import Opcode

        class _FastMessageIndex(message_index):  # type: ignore[misc, valid-type]
            def write(self, stream: Any) -> None:
                if type(stream) is not record_builder:  # pragma: no cover - defensive
                    return super().write(stream)
                recs = np.asarray(self.records, dtype="<u8").reshape(-1, 2)
                stream.start_record(Opcode.MESSAGE_INDEX)
                stream.write(struct.pack("<HI", self.channel_id, 16 * len(recs)) + recs.tobytes())
                stream.finish_record()

        _FAST_INDEX_CLASS = _FastMessageIndex
    return _FAST_INDEX_CLASS


def add_messages(writer: Writer, messages: Sequence[tuple[int, int, bytes, int]]) -> None:
    """Add ``(channel_id, time_ns, data, sequence)`` messages (publish_time = log_time).

    ``Writer.add_message`` costs ~4.5 us a message (a dataclass, six ``struct.pack`` calls and
    two seeks a record), ~40 ms for the ~9,000 messages of a 20 s run logged at 50 Hz.  This
    does exactly what calling it once a message would do on a chunked writer -- statistics,
    chunk time range, message indexes, record bytes, finishing a chunk once it exceeds
    ``chunk_size`` -- in a tight loop with one ``struct.pack`` a message; its message-index
    records write the same bytes with one pack instead of two an entry.  It relies on
    mcap-python 1.x internals and falls back to ``Writer.add_message`` when they are not as
    expected, or when ``FAST_ADD`` is False.
    """
    fast = FAST_ADD
    if fast:
        try:
            from mcap._chunk_builder import ChunkBuilder
            from mcap.data_stream import RecordBuilder
            from mcap.records import MessageIndex, Statistics

            cb = writer._Writer__chunk_builder  # type: ignore[attr-defined]
            stats = writer._Writer__statistics  # type: ignore[attr-defined]
            chunk_size = int(writer._Writer__chunk_size)  # type: ignore[attr-defined]
            finalize = writer._Writer__finalize_chunk  # type: ignore[attr-defined]
            index_cls = _fast_message_index_class(MessageIndex, RecordBuilder)
            fast = (
                type(cb) is ChunkBuilder
                and type(cb.record_writer) is RecordBuilder
                and type(cb.record_writer._buffer) is io.BytesIO
                and isinstance(cb.message_indices, dict)
                and isinstance(stats, Statistics)
                and hasattr(stats.channel_message_counts, "default_factory")
                and callable(finalize)
            )
        except Exception:
            fast = False
    if not fast:
        add = writer.add_message
        for ch, t, data, seq in messages:
            add(ch, t, data, t, seq)
        return

    pack = _MESSAGE_HEADER.pack
    opcode, fixed, head = _MESSAGE_OPCODE, _MESSAGE_FIXED, 9 + _MESSAGE_FIXED
    counts = stats.channel_message_counts
    s_count, s_start, s_end = stats.message_count, stats.message_start_time, stats.message_end_time
    c_num, c_start, c_end = cb.num_messages, cb.message_start_time, cb.message_end_time
    indices = cb.message_indices
    off = cb.record_writer._buffer.tell()
    parts: list[bytes] = []
    append = parts.append

    def hand_back() -> None:  # write the pending records and the counters back into mcap
        cb.record_writer._buffer.write(b"".join(parts))
        parts.clear()
        cb.num_messages, cb.message_start_time, cb.message_end_time = c_num, c_start, c_end
        stats.message_count, stats.message_start_time, stats.message_end_time = s_count, s_start, s_end

    for ch, t, data, seq in messages:
        # Writer.add_message: file statistics
        if s_count == 0 or t < s_start:
            s_start = t
        if t > s_end:
            s_end = t
        s_count += 1
        counts[ch] += 1
        # ChunkBuilder.add_message: chunk time range and message index
        if c_num == 0 or t < c_start:
            c_start = t
        if t > c_end:
            c_end = t
        index = indices.get(ch)
        if not index:
            index = indices[ch] = index_cls(channel_id=ch, records=[])
        index.records.append((t, off))
        c_num += 1
        # Message.write
        size = len(data)
        append(pack(opcode, fixed + size, ch, seq, t, t))
        append(data)
        off += head + size
        # Writer.__maybe_finalize_chunk
        if off > chunk_size:
            hand_back()
            finalize()
            cb = writer._Writer__chunk_builder  # type: ignore[attr-defined]
            c_num, c_start, c_end = cb.num_messages, cb.message_start_time, cb.message_end_time
            indices = cb.message_indices
            off = cb.record_writer._buffer.tell()
    hand_back()

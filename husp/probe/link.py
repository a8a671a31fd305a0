"""The host side of the probe's serial line: opens the port (a USB serial device or the
virtual probe's pseudo-terminal) with pyserial, decodes the frames with husp.probe.wire and
keeps the statistics a user or a reconnect policy needs (frames, drops from sequence gaps,
CRC/COBS errors, bytes dropped, the probe's last HELLO)."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import serial

from husp.probe import wire


@dataclass
class LinkStats:
    """What arrived on the line. `dropped` counts frames the probe sent that never arrived
    (gaps in the sequence numbers, modulo 65536); the decoder's counters say what damaged
    bytes were thrown away."""

    frames: int = 0
    dropped: int = 0
    duplicates: int = 0  # frames with the same number as the one before (not losses)
    resyncs: int = 0  # frames numbered behind the one before: the count re-based
    bytes_read: int = 0
    by_type: Counter = field(default_factory=Counter)
    decoder: wire.DecoderStats = field(default_factory=wire.DecoderStats)

    @property
    def crc_errors(self) -> int:
        return self.decoder.crc_errors

    def as_dict(self) -> dict:
        return {
            "frames": self.frames,
            "dropped": self.dropped,
            "duplicates": self.duplicates,
            "resyncs": self.resyncs,
            "bytes_read": self.bytes_read,
            "by_type": dict(self.by_type),
            **{f"decoder_{k}": v for k, v in self.decoder.as_dict().items()},
        }


class ProbeLink:
    """One probe on one port. `read()` returns the messages that arrived since the last
    call; `send()` / `command()` talk to the probe (HELLO on request, raw mode, ...)."""

    def __init__(self, port: str, baud: int = 115200, flush: bool = True, hello: bool = True):
        self.port = port
        self.baud = baud
        self._flush = flush
        self._hello = hello
        self._serial: serial.Serial | None = None
        self._decoder = wire.Decoder()
        self._tracker = wire.SequenceTracker()
        self._encoder = wire.Encoder()
        self.stats = LinkStats(decoder=self._decoder.stats)
        self.hello: wire.Hello | None = None
        self.calibration: wire.Calibration | None = None
        self.last_status: wire.StatusReport | None = None
        self.hung_up = False

    def open(self) -> ProbeLink:
        """Opens the port in raw mode (pyserial sets 8N1, no flow control, no echo) and,
        unless hello=False, asks the probe for a HELLO: pyserial discards what was queued
        before the port was opened (the probe's start-up HELLO with it), and a host that
        connects late should not wait for the periodic one. flush=False keeps whatever
        arrives between pyserial's open and ours."""
        self._serial = serial.Serial(self.port, self.baud, timeout=0, write_timeout=1.0)
        if self._flush:
            self._serial.reset_input_buffer()  # frames queued before we came are stale
        if self._hello:
            self.request_hello()
        return self

    def close(self) -> None:
        if self._serial is not None:
            self._serial.close()
            self._serial = None

    def __enter__(self) -> ProbeLink:
        return self.open() if self._serial is None else self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._serial is not None and self._serial.is_open

    def feed(self, data: bytes) -> list[wire.Message]:
        """Decode bytes obtained elsewhere (a recording) with the same bookkeeping."""
        self.stats.bytes_read += len(data)
        msgs = self._decoder.feed(data)
        for m in msgs:
            self.stats.frames += 1
            self.stats.by_type[m.TYPE.name] += 1
            self.stats.dropped += self._tracker.update(m)
            self.stats.duplicates = self._tracker.duplicates
            self.stats.resyncs = self._tracker.resyncs
            if isinstance(m, wire.Hello):
                self.hello = m
            elif isinstance(m, wire.Calibration):
                self.calibration = m
            elif isinstance(m, wire.StatusReport):
                self.last_status = m
        return msgs

    def read(self, timeout: float = 0.0) -> list[wire.Message]:
        """Messages available now; waits up to `timeout` s for the first one. Raises
        serial.SerialException when the port went away (unplugged probe, probe stopped)."""
        if self._serial is None:
            raise serial.SerialException(f"{self.port} is not open")
        deadline = time.monotonic() + timeout
        out: list[wire.Message] = []
        while True:
            try:
                waiting = self._serial.in_waiting
                data = self._serial.read(waiting) if waiting else b""
            except OSError as e:  # EIO: the other end hung up (pty closed, USB unplugged)
                raise serial.SerialException(f"{self.port}: {e}") from e
            if data:
                out += self.feed(data)
            if out or time.monotonic() >= deadline:
                return out
            time.sleep(0.005)

    def read_for(self, seconds: float) -> list[wire.Message]:
        """Everything that arrives during `seconds`; returns early, with what it got, when
        the other end hangs up (then `hung_up` is True)."""
        end = time.monotonic() + seconds
        out: list[wire.Message] = []
        while (left := end - time.monotonic()) > 0:
            try:
                out += self.read(timeout=min(left, 0.05))
            except serial.SerialException:
                self.hung_up = True
                break
        return out

    def wait_for(
        self,
        kind: type[wire.Message],
        timeout: float = 5.0,
        where: Callable[[wire.Message], bool] | None = None,
    ) -> wire.Message | None:
        """The next message of a type (and satisfying `where`, if given); the others are
        still counted. None on timeout."""
        end = time.monotonic() + timeout
        while (left := end - time.monotonic()) > 0:
            for m in self.read(timeout=min(left, 0.05)):
                if isinstance(m, kind) and (where is None or where(m)):
                    return m
        return None

    def send(self, msg: wire.Message) -> None:
        if self._serial is None:
            raise serial.SerialException(f"{self.port} is not open")
        self._serial.write(self._encoder.encode(msg))
        self._serial.flush()

    def command(self, code: wire.CommandCode, arg: int = 0) -> None:
        self.send(wire.Command(code=int(code), arg=int(arg)))

    def request_hello(self) -> None:
        self.command(wire.CommandCode.REQUEST_HELLO)

    def set_mode(self, mode: wire.Mode) -> None:
        self.command(wire.CommandCode.SET_MODE, int(mode))

    def write_raw(self, data: bytes) -> None:
        """Bytes as they are (tests: garbage on the host->probe direction)."""
        if self._serial is None:
            raise serial.SerialException(f"{self.port} is not open")
        self._serial.write(data)
        self._serial.flush()

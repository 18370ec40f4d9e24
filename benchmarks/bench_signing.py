"""Benchmark: signing and verifying the lockstep loop's frames (autopilot.link.signing).

Prints the median over repeats of the time per call, for the frames the lockstep loop
moves (HIL_ACTUATOR_CONTROLS, 81-byte payload; LOCAL_POSITION_NED + ATTITUDE, one datagram
of two 28-byte payloads), and pymavlink's own signed encode and decode for comparison. The
loop moves about 28,000 frames/s without signing (issue 12's target: lockstep speed with
signing >= 0.8 of without), so each microsecond per frame costs about 3 % of it.

    python benchmarks/bench_signing.py
"""

from __future__ import annotations

import statistics
import time

from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec
from autopilot.link.signing import Signer, SigningClock, Verifier, new_key


def per_call_us(fn, n: int = 50000, repeats: int = 7) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times) * 1e6


def main() -> None:
    key = new_key()
    clock = SigningClock(time.time)
    signer = Signer(key, clock, link_id=1)
    hil = fastcodec.encode_hil(7, 1, 1, 123456789, [0.1] * 16, 0, 0)
    state = fastcodec.encode_state(9, 250, 191, 12345, 1.0, 2.0, 3.0, 0.4, 0.5, 0.6, 0.7)
    signed_hil = signer.sign(hil)

    def verify_hil():
        # a fresh verifier per batch would hide the dict lookup; instead reset the stream
        # so the same frame keeps being new (the cost measured is that of an accepted frame)
        verifier._streams.clear()
        verifier.check(signed_hil)

    verifier = Verifier(key, SigningClock(time.time))
    signed_state = signer.sign_datagram(state)

    def filter_state():
        verifier._streams.clear()
        verifier.filter(signed_state)

    tx = mav.MAVLink(None, 1, 1)
    tx.signing.secret_key, tx.signing.sign_outgoing, tx.signing.link_id = key, True, 1
    tx.signing.timestamp = clock.now()
    msg = tx.hil_actuator_controls_encode(123456789, [0.1] * 16, 0, 0)
    rx = mav.MAVLink(None, 250, 191)
    rx.signing.secret_key = key
    pm_signed = msg.pack(tx)

    def pymavlink_decode():
        rx.signing.stream_timestamps.clear()
        rx.decode(bytearray(pm_signed))

    rows = [
        ("sign HIL_ACTUATOR_CONTROLS (1 frame)", lambda: signer.sign(hil)),
        ("verify HIL_ACTUATOR_CONTROLS (1 frame)", verify_hil),
        ("sign_datagram LPN+ATT (2 frames)", lambda: signer.sign_datagram(state)),
        ("filter LPN+ATT (2 frames)", filter_state),
        ("strip_signature HIL (1 frame)", lambda: fastcodec_strip(signed_hil)),
        ("[ref] fastcodec.encode_hil, unsigned",
         lambda: fastcodec.encode_hil(7, 1, 1, 123456789, [0.1] * 16, 0, 0)),
        ("[ref] pymavlink pack HIL, signed", lambda: msg.pack(tx)),
        ("[ref] pymavlink decode HIL, signed", pymavlink_decode),
    ]
    print("operation                                   us per call")
    for name, fn in rows:
        print(f"{name:42s}  {per_call_us(fn):10.2f}")
    print(f"frames accepted in the run: {verifier.totals}")


def fastcodec_strip(frame: bytes) -> bytes:
    from autopilot.link.signing import strip_signature
    return strip_signature(frame)


if __name__ == "__main__":
    main()

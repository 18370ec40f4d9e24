"""Benchmark: signing and verifying the lockstep loop's frames (autopilot.link.signing).

Prints the median over repeats of the CPU time per call, for the frames the lockstep loop
moves (HIL_ACTUATOR_CONTROLS, 81-byte payload; LOCAL_POSITION_NED + ATTITUDE, one datagram
of two 28-byte payloads), and pymavlink's own signed encode and decode for comparison, then
the CPU time signing adds to one lockstep step (the two processes take turns, so their
costs add up). The target, lockstep speed with signing >= 0.8 of without, is measured by
``benchmarks/bench_sitl.py --signing``.

    python benchmarks/bench_signing.py
"""

from __future__ import annotations

import statistics
import time

from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec
from autopilot.link.signing import Signer, SigningClock, Verifier, new_key, strip_signature


def per_call_us(fn, n: int = 50000, repeats: int = 7) -> float:
    """Median CPU time per call of this process (time.process_time, so that other load on
    a shared machine inflates the figures less than wall time would)."""
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(n):
            fn()
        times.append((time.process_time() - t0) / n)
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
        verifier.filter(signed_hil)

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

    def encode_state(sign=None):
        return fastcodec.encode_state(9, 250, 191, 12345, 1.0, 2.0, 3.0, 0.4, 0.5, 0.6, 0.7,
                                      sign)

    def encode_hil(sign=None):
        return fastcodec.encode_hil(7, 1, 1, 123456789, [0.1] * 16, 0, 0, sign)

    rows = [
        ("encode_state LPN+ATT, unsigned", encode_state),
        ("encode_state LPN+ATT, signed (seal)", lambda: encode_state(signer)),
        ("encode_hil, unsigned", encode_hil),
        ("encode_hil, signed (seal)", lambda: encode_hil(signer)),
        ("sign HIL_ACTUATOR_CONTROLS (1 frame)", lambda: signer.sign(hil)),
        ("verify HIL_ACTUATOR_CONTROLS (1 frame)", verify_hil),
        ("sign_datagram LPN+ATT (2 frames)", lambda: signer.sign_datagram(state)),
        ("filter LPN+ATT (2 frames)", filter_state),
        ("strip_signature HIL (1 frame)", lambda: strip_signature(signed_hil)),
        ("[ref] pymavlink pack HIL, signed", lambda: msg.pack(tx)),
        ("[ref] pymavlink decode HIL, signed", pymavlink_decode),
    ]
    print("operation                                   us per call")
    us = {}
    for name, fn in rows:
        us[name] = per_call_us(fn)
        print(f"{name:42s}  {us[name]:10.2f}")
    # One lockstep step moves LPN+ATT (sim -> autopilot) and HIL (autopilot -> sim); the
    # two processes run one after the other, so their signing costs add up per step. Both
    # encode signed (fastcodec with a signer) and verify with Verifier.filter.
    added = (us["encode_state LPN+ATT, signed (seal)"] - us["encode_state LPN+ATT, unsigned"]
             + us["encode_hil, signed (seal)"] - us["encode_hil, unsigned"]
             + us["verify HIL_ACTUATOR_CONTROLS (1 frame)"] + us["filter LPN+ATT (2 frames)"])
    print(f"added per lockstep step (sim + autopilot): {added:.2f} us of CPU in this hot "
          "loop: six SHA-256 (3 frames signed, 3 verified) and their Python. The lockstep "
          "runs the same code 2-3x slower than a hot loop (each process resumes cold after "
          "waiting for the other), the signed part and the unsigned part alike: measure the "
          "ratio with python benchmarks/bench_sitl.py --signing")


if __name__ == "__main__":
    main()

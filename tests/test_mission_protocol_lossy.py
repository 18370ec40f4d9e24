"""Mission microservice over a lossy, duplicating, reordering in-memory network.

`SimNet` drops 20 % of the datagrams and duplicates 5 % in each direction, with 1-40 ms of
random latency (so copies overtake each other). Hypothesis draws the mission and the seed
of the network's RNG (derandomized by the project's profile, so every run is the same). A
seed, not ``st.randoms()``: hypothesis would steer each draw of its own Random towards
"drop everything" while shrinking, which is not a 20 % loss.

Two budgets are used. With the spec's (250 ms item timeout, 5 retries) a transfer can
legitimately give up: at 20 % loss six silent 250-ms windows in a row happen now and then
(measured below). The correctness properties are therefore stated for the spec budget as
"exact success, or a clean failure with no partial or mixed mission", and "random uploads
and downloads succeed" is stated with 12 retries (giving up then needs 13 silent windows
in a row, about 0.2**13 ~ 1e-9 per window).
"""

import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lossy_relay import SimNet
from pymavlink.dialects.v20 import common as mav
from test_mission_protocol import OLD, same_items

from autopilot.mission.protocol import INT32_MAX, INT32_MIN, MissionItem
from autopilot.mission.server import MissionServer, MissionServerSettings, ServerState
from gcs_tools.mission.client import MissionClient, MissionClientSettings

DROP, DUP = 0.20, 0.05
ROBUST_SERVER = MissionServerSettings(max_retries=12)
ROBUST_CLIENT = MissionClientSettings(max_retries=12)

f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)
param = st.one_of(f32, st.just(math.nan))       # NaN in param1-4 means "default"
item_st = st.builds(
    MissionItem,
    command=st.sampled_from([mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_DO_CHANGE_SPEED,
                             mav.MAV_CMD_NAV_LOITER_TIME]),
    frame=st.sampled_from([mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                           mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_MISSION]),
    param1=param, param2=param, param3=param, param4=param,
    x=st.integers(INT32_MIN, INT32_MAX), y=st.integers(INT32_MIN, INT32_MAX), z=f32,
    autocontinue=st.integers(0, 1))


def missions(min_size: int = 0, max_size: int = 60):
    """Lists of items, the first marked current (as a download reports it); the size is
    drawn first so that long missions are as likely as short ones."""
    return st.integers(min_size, max_size).flatmap(
        lambda n: st.lists(item_st, min_size=n, max_size=n)).map(
        lambda items: [it.replace(current=int(i == 0)) for i, it in enumerate(items)])


class Net:
    """Vehicle (MissionServer, OLD installed) and GCS (MissionClient) on a lossy SimNet."""

    def __init__(self, rng, server_settings=None, client_settings=None):
        self.net = SimNet(rng, drop=DROP, duplicate=DUP)
        self.vehicle = self.net.endpoint("vehicle", 1, 1)
        self.gcs = self.net.endpoint("gcs", 255, 190)
        self.missions: list = []
        self.server = MissionServer(self.vehicle.send, lambda items: ("ok", len(items)),
                                    lambda items, obj: self.missions.append(items),
                                    settings=server_settings)
        self.server.install(OLD)
        self.client = MissionClient(self.gcs.send, settings=client_settings)
        self.vehicle.party = self.server
        self.gcs.party = self.client

    def run(self, start, t=600.0):
        start(self.net.now)
        assert self.net.drive(lambda: not self.client.busy, self.net.now + t)
        return self.client.result


@settings(max_examples=60)
@given(items=missions(), seed=st.integers(0, 2**32 - 1))
@pytest.mark.slow
def test_random_uploads_and_downloads_succeed_exactly(items, seed):
    n = Net(random.Random(seed), ROBUST_SERVER, ROBUST_CLIENT)
    up = n.run(lambda now: n.client.upload(items, now))
    assert up.ok, up.message
    assert same_items(n.server.items, items)
    assert len(n.missions) == 1 and same_items(n.missions[0], items)  # applied once
    down = n.run(n.client.download)
    assert down.ok, down.message
    assert same_items(down.items, items)


@settings(max_examples=60)
@given(items=missions(1), seed=st.integers(0, 2**32 - 1))
@pytest.mark.slow
def test_spec_budget_never_leaves_a_partial_or_mixed_mission(items, seed):
    """With the spec's timeouts and retries: a success is exact; a failure leaves the old
    mission or (if only the final ACK never got through) exactly the new one."""
    n = Net(random.Random(seed))
    up = n.run(lambda now: n.client.upload(items, now))
    if up.ok:
        assert same_items(n.server.items, items)
    else:
        assert n.server.items == OLD or same_items(n.server.items, items), up.message
    assert len(n.missions) <= 1
    assert n.net.drive(lambda: n.server.state is ServerState.IDLE, n.net.now + 20)


@settings(max_examples=40)
@given(items=missions(2), cut=st.floats(0.0, 0.99),
       seed=st.integers(0, 2**32 - 1))
@pytest.mark.slow
def test_upload_cut_off_under_loss_keeps_the_old_mission(items, cut, seed):
    """The GCS goes silent right after sending item k = cut * (n - 2) (so the last item is
    never sent): the vehicle (spec budget) abandons the upload and keeps OLD. The GCS has
    12 retries, so it is still uploading when it is cut (giving up before needs 13 silent
    windows in a row, about 1e-9): every example reaches the cut."""
    n = Net(random.Random(seed), client_settings=ROBUST_CLIENT)
    k = int(cut * (len(items) - 1))
    n.client.upload(items, n.net.now)
    assert n.net.drive(lambda: n.client._max_req >= k or not n.client.busy,
                       n.net.now + 600)
    assert n.client.busy, n.client.result
    n.net.muted.add("gcs")
    assert n.net.drive(lambda: n.server.state is ServerState.IDLE, n.net.now + 20)
    assert n.server.items == OLD and n.missions == []


@pytest.mark.slow
def test_spec_budget_success_rates_at_20_percent_loss():
    """Measured, not assumed: 200 seeded 30-item uploads and downloads with the spec's
    budget. A download is the weaker of the two (only the GCS retries). Also checks that
    the network did what it claims and that duplicates do not snowball into traffic."""
    ups = downs = sent = dropped = duplicated = reordered = delivered = 0
    runs, size = 200, 30
    for seed in range(runs):
        items = [MissionItem(x=i, y=-i, z=float(i), current=int(i == 0)) for i in range(size)]
        n = Net(random.Random(seed))
        ups += n.run(lambda now, n=n, items=items: n.client.upload(items, now)).ok
        downs += n.run(n.client.download).ok
        sent += len(n.vehicle.sent) + len(n.gcs.sent)
        dropped += n.net.dropped
        duplicated += n.net.duplicated
        reordered += n.net.reordered
        delivered += n.net.delivered
    drop_rate = dropped / (sent - 0)
    print(f"\nspec budget, {size} items, 20 % drop + 5 % dup: uploads {ups}/{runs} ok, "
          f"downloads {downs}/{runs} ok; {sent / runs / size:.2f} messages per item "
          f"(both ways, up + down); drop {drop_rate:.3f}, {duplicated} duplicated, "
          f"{reordered} reordered")
    # Giving up needs 6 silent 250-ms windows: ~0.2**6 per window when both sides retry
    # (upload), 0.36**6 = 0.2 % per item when only the GCS does (download): ~100 %, ~94 %.
    assert ups >= 0.98 * runs
    assert downs >= 0.85 * runs
    assert abs(drop_rate - DROP) < 0.02 and duplicated > 0 and reordered > 0
    # Lossless, an item costs 4 messages (request + item, up and down). Loss adds
    # re-sends; a re-request per duplicate would instead grow without bound.
    assert sent / runs / size < 7.0

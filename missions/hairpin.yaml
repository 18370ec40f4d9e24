# The first waypoint is 31.6 m behind the vehicle, which starts at cruise speed heading
# north: the reference brakes and turns round (a U-turn, never a reversal). Then 70 m legs
# at 1.0 m/s joined by two 180-degree hairpins 10 m wide, flown at 0.83 m/s (turn radius
# 5 m: sqrt(0.14 * 5) = 0.84 m/s).
name: hairpin
description: first waypoint behind the start, 180-degree hairpins 10 m apart
start: {north_m: 0.0, east_m: 0.0, heading_deg: 0.0, speed_m_s: 1.5}
items:
  - waypoint: {north_m: -30.0, east_m: 10.0}
  - waypoint: {north_m: 40.0, east_m: 10.0, speed_m_s: 1.0}
  - waypoint: {north_m: 40.0, east_m: 20.0}
  - waypoint: {north_m: -30.0, east_m: 20.0}
  - waypoint: {north_m: -30.0, east_m: 30.0}
  - waypoint: {north_m: 40.0, east_m: 30.0}

# Loiters, with positions as latitude/longitude about the origin (converted to north/east
# by the local flat-earth approximation, see autopilot/mission/geo.py):
#   waypoint 50 m north; 1.5 turns clockwise (radius 20 m) about a point 80 m north;
#   slow to 1.2 m/s; a waypoint 80 m north, 60 m east; 120 s counter-clockwise (radius
#   25 m) about 40 m north, 60 m east; an unlimited loiter (radius 20 m) 30 m east.
name: loiter
description: loiter turns, loiter time, unlimited loiter; positions in lat/lon
origin: {lat_deg: 41.5245, lon_deg: -70.6712}
start: {north_m: 0.0, east_m: 0.0, heading_deg: 0.0, speed_m_s: 0.0}
items:
  - waypoint: {lat_deg: 41.5249497, lon_deg: -70.6712}
  - loiter: {lat_deg: 41.5252195, lon_deg: -70.6712, radius_m: 20.0, direction: clockwise,
             turns: 1.5}
  - speed: {speed_m_s: 1.2}
  - waypoint: {lat_deg: 41.5252195, lon_deg: -70.6704793}
  - loiter: {lat_deg: 41.5248597, lon_deg: -70.6704793, radius_m: 25.0,
             direction: counterclockwise, time_s: 120.0}
  - loiter: {lat_deg: 41.5245, lon_deg: -70.6708396, radius_m: 20.0, direction: clockwise}

# A 60 m square with four 90-degree corners, back to the start, then the default loiter
# about the last corner (the start). The vehicle starts at rest heading north.
name: square
description: 60 m square, 90-degree corners
start: {north_m: 0.0, east_m: 0.0, heading_deg: 0.0, speed_m_s: 0.0}
items:
  - waypoint: {north_m: 60.0, east_m: 0.0}
  - waypoint: {north_m: 60.0, east_m: 60.0}
  - waypoint: {north_m: 0.0, east_m: 60.0}
  - waypoint: {north_m: 0.0, east_m: 0.0}

# Dryden turbulence, type dryden_lateral (Problem 4.4; docs/shaping-filters.md for the spectra).
name: dryden_lateral
description: Dryden turbulence at 50 m/s airspeed with a 533 m length scale
blocks:
  - name: gust
    type: dryden_lateral
    sigma: 1.5                 # turbulence intensity, m/s
    length_scale: 533.0        # m
    airspeed: 50.0             # m/s
    units: m/s

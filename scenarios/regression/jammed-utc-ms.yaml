# Open-sky kart with a wideband jammer (J/N 20 dB ≈ 20 dB C/N0 drop, the ladder's "strong") from
# 15 s to 25 s, through ultra-tight vector tracking with odometer and camera aiding (utc-ms): the
# mode that keeps its fixes there (GNSS-only utc coasts on the INS alone, which is not a fix after
# max_inertial_coast_s; docs/fusion.md). Scored over the jammed interval.
name: jammed-utc-ms
scenario: ../open-sky-kart.yaml
duration_s: 30
impairments:
  - {type: wideband, jn_db: 20, bandwidth_hz: 2.0e6, start_s: 15, end_s: 25}
receiver: {mode: utc-ms, start: hot}
score: {window_s: [15, 25]}
guard:
  availability_pct: {min: 95}
  hpe_p95_m: {max_increase_m: 1.0, max: 20.0}

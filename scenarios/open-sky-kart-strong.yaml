# The open-sky kart (scenarios/open-sky-kart.yaml) with stronger signals, 49 dB-Hz at the
# reference instead of 45 (a good roof antenna under open sky; the receiver reads a median of
# 45.9 dB-Hz on the kart's satellites against 42-44 with 45). Used by the jamming ladder
# (scenarios/campaigns/jamming-ladder.yaml): the thesis' medium level left its vector-tracked
# satellites above the 35 dB-Hz exclusion, which a 12 dB drop from 43.5 dB-Hz cannot
# (docs/fusion.md, "Jamming ladder"). Everything else is the kart scenario.
name: open-sky-kart-strong
description: kart laps in a campus car park, open sky, strong signals (49 dB-Hz)
seed: 101
duration_s: 300
start_gps: 2022-01-01T12:00:00
nav: data/brdc0010.22n
frontend: {sample_rate_hz: 4.0e6, if_freq_hz: 0.0, bandwidth_hz: 2.5e6, sample_format: ci8}
trajectory:
  type: kart-loop
  center: [45.0625, 7.6622, 250.0]
  length_m: 40.0
  width_m: 20.0
  max_speed_mps: 1.0
  stop_dwell_s: 5.0
environment: {type: open-sky}
signals: {cn0_dbhz: 49, iono: true, tropo: true, elevation_mask_deg: 5}
sensors: {imu: {grade: consumer-mems}, odometer: {}, visual: {}}
clock: {bias_s: 1.0e-4, drift_ppm: 0.05}

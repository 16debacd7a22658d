# Open sky, kart laps in a campus car park (Torino-like, the thesis' open-sky case):
# 5 min at <= 1 m/s, one stop per lap, 10 GPS satellites above 5 deg at 12:00 GPS.
# Signals: 49 dB-Hz at zenith, 6 dB less towards the horizon (the receiver reads a median of
# 45.9 dB-Hz on the kart's satellites). The IS-GPS-200 minimum received power (-158.5 dBW) over a
# ~290 K system noise temperature gives about 45.5 dB-Hz; satellites deliver a few dB above the
# minimum and a patch antenna has some zenith gain, so open-sky receivers read 45-51 dB-Hz on high
# satellites. The jamming ladder depends on it: its medium level (-12 dB) must leave the brighter
# satellites near the 35 dB-Hz vector-tracking exclusion (docs/fusion.md, "Jamming ladder").
name: open-sky-kart
description: kart laps in a campus car park, open sky (Torino)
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

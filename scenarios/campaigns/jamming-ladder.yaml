# Jamming ladder on the open-sky kart (the thesis' jamming experiment; the signal levels it needs:
# docs/fusion.md "Jamming ladder"): a 2 MHz wideband jammer
# from 25 s to the end of a 60-s hot-start run, at three levels calibrated for C/N0 drops of about
# 5 / 12 / 20 dB, through every receiver mode; scored over the jammed interval (from 26 s, once the
# 1-s C/N0 estimates have seen the jammer). Free-inertial coasting is a valid fix only 1.5 s after
# the last GNSS update (fusion max_inertial_coast_s); odometer/camera aiding keeps tc-ms / utc-ms valid.
#   .venv/bin/python bench/jamming_ladder.py            # synthesizes once, prints the table
#   replaybench campaign scenarios/campaigns/jamming-ladder.yaml --out out/ladder   # the same cells
name: jamming-ladder
description: open-sky kart, wideband jamming light / medium / strong, all receiver modes
seed: 101
duration_s: 60
sources:
  - scenario: open-sky-kart      # scenarios/open-sky-kart.yaml
impairments:
  light: [{type: wideband, jn_db: 3.5, bandwidth_hz: 2.0e6, start_s: 25}]
  medium: [{type: wideband, jn_db: 11.7, bandwidth_hz: 2.0e6, start_s: 25}]
  strong: [{type: wideband, jn_db: 20.0, bandwidth_hz: 2.0e6, start_s: 25}]
# the scalar WLS (also the fusion modes' output before their filters start) excludes satellites
# below 35 dB-Hz, the vector-tracking exclusion threshold (the default 25 dB-Hz would keep it on
# satellites at medium)
receivers:
  - {mode: scalar, start: hot, pvt: {cn0_mask_dbhz: 35}}
  - {mode: tc, start: hot, pvt: {cn0_mask_dbhz: 35}}
  - {mode: tc-ms, start: hot, pvt: {cn0_mask_dbhz: 35}}
  - {mode: utc, start: hot, pvt: {cn0_mask_dbhz: 35}}
  - {mode: utc-ms, start: hot, pvt: {cn0_mask_dbhz: 35}}
score: {window_s: [26, 60]}

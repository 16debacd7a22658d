# The clean must-show cells of the multi-sensor navigation work (issue 6), every receiver mode on
#   - the open-sky kart, 60 s, scored from 15 s (the kart rests 10 s for the alignment; the fusion
#     filters start when it moves, at ~14 s, and output the scalar receiver's fix before that);
#   - the urban drive, 300 s, scored from 2 s (after the hot-start first fix).
# The scalar WLS excludes satellites below 35 dB-Hz (the vector-tracking exclusion threshold;
# the TC filters use their 38 dB-Hz default): facade echoes 6 dB below the direct signal are then
# not used, as in the fusion modes.
#   replaybench campaign scenarios/campaigns/fusion-must-show.yaml --out out/must-show --workers 2
name: fusion-must-show
description: open-sky kart and urban drive, clean, scalar vs tc / tc-ms / utc / utc-ms
seed: 101
duration_s: 60
sources:
  - scenario: open-sky-kart      # scenarios/open-sky-kart.yaml
  - scenario: urban-drive        # scenarios/urban-drive.yaml
impairments:
  clean: []
receivers:
  - {mode: scalar, start: hot, pvt: {cn0_mask_dbhz: 35}}
  - {mode: tc, start: hot, pvt: {cn0_mask_dbhz: 35}}
  - {mode: tc-ms, start: hot, pvt: {cn0_mask_dbhz: 35}}
  - {mode: utc, start: hot, pvt: {cn0_mask_dbhz: 35}}
  - {mode: utc-ms, start: hot, pvt: {cn0_mask_dbhz: 35}}
score: {window_s: [15, 60]}
overrides:
  - match: {source: urban-drive}
    seed: 202
    duration_s: 300
    score: {window_s: [2, 300]}

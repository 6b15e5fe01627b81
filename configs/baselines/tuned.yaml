# Tuned classical baselines, written by `python -m agents.tune` (docs/agents_benchmark.md).
# params: the agents bdot_tuned / pd_tuned of agents.benchmark; tuning.points:
# the sweep on the tuning seeds (median/p95 time, median energy [J]).
bdot:
  params:
    gain_scale: 4.0
    saturation: scale
  tuning:
    seeds:
    - 0
    - 31
    env_kwargs: {}
    success_tol: 0.05
    commit: 00724c2
    date: 2026-12-18 03:48 UTC
    points:
    - gain_scale: 1.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.8596122753124675
      detumble_orbits_p95: 1.056116470747882
      mtq_energy_j_median: 87.20465526954446
    - gain_scale: 2.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.4342979640948542
      detumble_orbits_p95: 0.532299047982168
      mtq_energy_j_median: 143.8055034897412
    - gain_scale: 4.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.3213857779318846
      detumble_orbits_p95: 0.48036120384776615
      mtq_energy_j_median: 226.15535201310206
    - gain_scale: 7.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.3588176649203886
      detumble_orbits_p95: 0.5162341628369842
      mtq_energy_j_median: 297.7700752666573
    - gain_scale: 10.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.37625652050562103
      detumble_orbits_p95: 0.674531411035662
      mtq_energy_j_median: 353.3066371223206
    - gain_scale: 15.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.36489484186675747
      detumble_orbits_p95: 0.7599906109061217
      mtq_energy_j_median: 400.561662601295
    - gain_scale: 25.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.39633762693710084
      detumble_orbits_p95: 0.9949131336459727
      mtq_energy_j_median: 423.8626941468146
    - gain_scale: 50.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.5234298926415978
      detumble_orbits_p95: 1.4364508650595447
      mtq_energy_j_median: 573.5324490944977
    - gain_scale: 1.0
      saturation: sign
      success_rate: 0.375
      detumble_orbits_median: 0.22996389865172673
      detumble_orbits_p95: 2.0986077346319476
      mtq_energy_j_median: 14847.861
pd:
  params:
    wn_rad_s: 0.3
    zeta: 0.9
    max_rate_deg_s: 1.3
  tuning:
    seeds:
    - 0
    - 31
    env_kwargs: {}
    success_tol: 0.05
    commit: 00724c2
    date: 2026-12-18 03:54 UTC
    points:
    - wn_rad_s: 0.04
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 0.8125
      settle_s_median: 196.25
      settle_s_p95: 486.5
      torque_impulse_nms_median: 0.001744683114595448
      energy_j_median: 180.1204560989006
    - wn_rad_s: 0.06
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 0.9375
      settle_s_median: 136.0
      settle_s_p95: 248.14999999999964
      torque_impulse_nms_median: 0.0019288983765753695
      energy_j_median: 180.12744494307364
    - wn_rad_s: 0.08
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 0.9375
      settle_s_median: 114.25
      settle_s_p95: 166.975
      torque_impulse_nms_median: 0.002057849215303711
      energy_j_median: 180.1341552127149
    - wn_rad_s: 0.11
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 0.9375
      settle_s_median: 101.0
      settle_s_p95: 154.04999999999995
      torque_impulse_nms_median: 0.0022718192261082884
      energy_j_median: 180.15973783739133
    - wn_rad_s: 0.15
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 0.9375
      settle_s_median: 88.25
      settle_s_p95: 145.8499999999999
      torque_impulse_nms_median: 0.002631322934106637
      energy_j_median: 180.18659951464122
    - wn_rad_s: 0.2
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 0.9375
      settle_s_median: 82.25
      settle_s_p95: 132.42499999999995
      torque_impulse_nms_median: 0.0030688326865248904
      energy_j_median: 180.21808380343384
    - wn_rad_s: 0.3
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 0.9375
      settle_s_median: 79.25
      settle_s_p95: 142.52499999999998
      torque_impulse_nms_median: 0.0040447956346261645
      energy_j_median: 180.2818354889772
    - wn_rad_s: 0.3
      zeta: 0.7
      max_rate_deg_s: 0.8
      success_rate: 0.9375
      settle_s_median: 80.75
      settle_s_p95: 133.24999999999994
      torque_impulse_nms_median: 0.0035220902967998922
      energy_j_median: 180.26026114675494
    - wn_rad_s: 0.3
      zeta: 1.2
      max_rate_deg_s: 0.8
      success_rate: 0.9375
      settle_s_median: 87.75
      settle_s_p95: 130.55
      torque_impulse_nms_median: 0.00486140717562402
      energy_j_median: 180.33162027518816
    - wn_rad_s: 0.3
      zeta: 0.9
      max_rate_deg_s: 0.5
      success_rate: 0.96875
      settle_s_median: 124.5
      settle_s_p95: 220.5
      torque_impulse_nms_median: 0.003614004627812386
      energy_j_median: 180.25179319828712
    - wn_rad_s: 0.3
      zeta: 0.9
      max_rate_deg_s: 1.0
      success_rate: 0.9375
      settle_s_median: 62.75
      settle_s_p95: 125.22499999999985
      torque_impulse_nms_median: 0.0043434543733949
      energy_j_median: 180.31618905137208
    - wn_rad_s: 0.3
      zeta: 0.9
      max_rate_deg_s: 1.3
      success_rate: 0.9375
      settle_s_median: 55.5
      settle_s_p95: 183.9249999999998
      torque_impulse_nms_median: 0.004825189212361237
      energy_j_median: 180.38344924587685

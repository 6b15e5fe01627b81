# Tuned classical baselines, written by `python -m agents.tune` (docs/agents_benchmark.md).
# params: the agents bdot_tuned / pd_tuned / mode_tuned of agents.benchmark;
# tuning.points: the sweep on the tuning seeds (median/p95 time, median energy [J]).
bdot:
  params:
    gain_scale: 7.0
    saturation: clip
  tuning:
    seeds:
    - 0
    - 31
    env_kwargs: {}
    success_tol: 0.05
    commit: 6abf35a
    date: 2026-12-18 13:07 UTC
    points:
    - gain_scale: 1.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.8597003503406757
      detumble_orbits_p95: 1.0560548182281364
      mtq_energy_j_median: 87.27755443132054
      energy_j_median: 87.27755443132054
    - gain_scale: 1.5
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.560597554545477
      detumble_orbits_p95: 0.7486465472729001
      mtq_energy_j_median: 119.55229055485803
      energy_j_median: 119.55229055485803
    - gain_scale: 2.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.434209889066646
      detumble_orbits_p95: 0.5322197804567805
      mtq_energy_j_median: 143.93353650679836
      energy_j_median: 143.93353650679836
    - gain_scale: 2.5
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.3695628183617944
      detumble_orbits_p95: 0.47357942667573133
      mtq_energy_j_median: 165.4917090938029
      energy_j_median: 165.4917090938029
    - gain_scale: 3.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.347103686168692
      detumble_orbits_p95: 0.4688145676496653
      mtq_energy_j_median: 188.73204546570153
      energy_j_median: 188.73204546570153
    - gain_scale: 4.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.3213857779318846
      detumble_orbits_p95: 0.48012340127160386
      mtq_energy_j_median: 226.266562685822
      energy_j_median: 226.266562685822
    - gain_scale: 5.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.33741543306578514
      detumble_orbits_p95: 0.49713949672143676
      mtq_energy_j_median: 261.4765084877766
      energy_j_median: 261.4765084877766
    - gain_scale: 7.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.3588176649203886
      detumble_orbits_p95: 0.5156088301367057
      mtq_energy_j_median: 297.8764157324499
      energy_j_median: 297.8764157324499
    - gain_scale: 10.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.3825098475084064
      detumble_orbits_p95: 0.6738091958043544
      mtq_energy_j_median: 353.3573672052087
      energy_j_median: 353.3573672052087
    - gain_scale: 15.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.37519962016712205
      detumble_orbits_p95: 0.7590482081042935
      mtq_energy_j_median: 400.4845280156376
      energy_j_median: 400.4845280156376
    - gain_scale: 25.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.3951926515703936
      detumble_orbits_p95: 0.9944815660077524
      mtq_energy_j_median: 424.35014942363125
      energy_j_median: 424.35014942363125
    - gain_scale: 50.0
      saturation: scale
      success_rate: 1.0
      detumble_orbits_median: 0.5303878198700491
      detumble_orbits_p95: 1.4362923300087698
      mtq_energy_j_median: 573.7188028049793
      energy_j_median: 573.7188028049793
    - gain_scale: 1.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.8597003503406757
      detumble_orbits_p95: 1.0561340857535237
      mtq_energy_j_median: 87.81126731876626
      energy_j_median: 87.81126731876626
    - gain_scale: 1.5
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.5600691043762276
      detumble_orbits_p95: 0.7471316567877183
      mtq_energy_j_median: 123.16557680825329
      energy_j_median: 123.16557680825329
    - gain_scale: 2.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.4349144892923119
      detumble_orbits_p95: 0.5229454799864525
      mtq_energy_j_median: 152.21428581747352
      energy_j_median: 152.21428581747352
    - gain_scale: 2.5
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.36912244322075316
      detumble_orbits_p95: 0.46900833271172343
      mtq_energy_j_median: 177.30624624676048
      energy_j_median: 177.30624624676048
    - gain_scale: 3.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.3462229358866096
      detumble_orbits_p95: 0.4643491637195073
      mtq_energy_j_median: 198.68953595326315
      energy_j_median: 198.68953595326315
    - gain_scale: 4.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.32182615307292584
      detumble_orbits_p95: 0.4722142637385035
      mtq_energy_j_median: 237.56222539232678
      energy_j_median: 237.56222539232678
    - gain_scale: 5.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.31381132550597557
      detumble_orbits_p95: 0.4920751825994627
      mtq_energy_j_median: 279.84971438243986
      energy_j_median: 279.84971438243986
    - gain_scale: 7.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.2792859144483437
      detumble_orbits_p95: 0.5310748050900734
      mtq_energy_j_median: 354.0046797557772
      energy_j_median: 354.0046797557772
    - gain_scale: 10.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.29681284506178435
      detumble_orbits_p95: 0.6867650324537872
      mtq_energy_j_median: 421.73844349866397
      energy_j_median: 421.73844349866397
    - gain_scale: 15.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.31751047669072185
      detumble_orbits_p95: 0.7772268939264753
      mtq_energy_j_median: 522.6827424590612
      energy_j_median: 522.6827424590612
    - gain_scale: 25.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.3666563424309224
      detumble_orbits_p95: 1.041909968697892
      mtq_energy_j_median: 692.8206878543974
      energy_j_median: 692.8206878543974
    - gain_scale: 50.0
      saturation: clip
      success_rate: 1.0
      detumble_orbits_median: 0.580766736005165
      detumble_orbits_p95: 1.5071927277164066
      mtq_energy_j_median: 877.8302477372386
      energy_j_median: 877.8302477372386
    - gain_scale: 1.0
      saturation: sign
      success_rate: 0.375
      detumble_orbits_median: 0.24801927943441687
      detumble_orbits_p95: 1.9314237160870578
      mtq_energy_j_median: 14848.719000000001
      energy_j_median: 14848.719000000001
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
    commit: d05f7e9
    date: 2026-12-18 09:18 UTC
    points:
    - wn_rad_s: 0.04
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 0.875
      settle_s_median: 202.25
      settle_s_p95: 374.525
      torque_impulse_nms_median: 0.0017447593242148856
      energy_j_median: 180.12082639719262
    - wn_rad_s: 0.06
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 0.96875
      settle_s_median: 136.0
      settle_s_p95: 177.5
      torque_impulse_nms_median: 0.0019289704250466313
      energy_j_median: 180.12781357471724
    - wn_rad_s: 0.08
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 1.0
      settle_s_median: 107.25
      settle_s_p95: 154.175
      torque_impulse_nms_median: 0.0020476602907932816
      energy_j_median: 180.13436239713423
    - wn_rad_s: 0.11
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 1.0
      settle_s_median: 94.5
      settle_s_p95: 140.9
      torque_impulse_nms_median: 0.002244773940767706
      energy_j_median: 180.16000251218247
    - wn_rad_s: 0.15
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 1.0
      settle_s_median: 85.5
      settle_s_p95: 131.35
      torque_impulse_nms_median: 0.0025970047111083623
      energy_j_median: 180.18819328210373
    - wn_rad_s: 0.2
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 1.0
      settle_s_median: 79.75
      settle_s_p95: 124.95
      torque_impulse_nms_median: 0.0030056211668886956
      energy_j_median: 180.21957264485383
    - wn_rad_s: 0.3
      zeta: 0.9
      max_rate_deg_s: 0.8
      success_rate: 1.0
      settle_s_median: 73.5
      settle_s_p95: 118.675
      torque_impulse_nms_median: 0.0038887551192268366
      energy_j_median: 180.27587783361975
    - wn_rad_s: 0.3
      zeta: 0.7
      max_rate_deg_s: 0.8
      success_rate: 1.0
      settle_s_median: 78.0
      settle_s_p95: 123.675
      torque_impulse_nms_median: 0.0033918514990168218
      energy_j_median: 180.24742232108238
    - wn_rad_s: 0.3
      zeta: 1.2
      max_rate_deg_s: 0.8
      success_rate: 1.0
      settle_s_median: 85.0
      settle_s_p95: 131.3
      torque_impulse_nms_median: 0.004788492378902187
      energy_j_median: 180.33300758906915
    - wn_rad_s: 0.3
      zeta: 0.9
      max_rate_deg_s: 0.5
      success_rate: 1.0
      settle_s_median: 111.75
      settle_s_p95: 182.9
      torque_impulse_nms_median: 0.0035723505635656028
      energy_j_median: 180.24075552566921
    - wn_rad_s: 0.3
      zeta: 0.9
      max_rate_deg_s: 1.0
      success_rate: 1.0
      settle_s_median: 60.75
      settle_s_p95: 102.35
      torque_impulse_nms_median: 0.004291102275978381
      energy_j_median: 180.31690165248722
    - wn_rad_s: 0.3
      zeta: 0.9
      max_rate_deg_s: 1.3
      success_rate: 1.0
      settle_s_median: 52.5
      settle_s_p95: 109.34999999999995
      torque_impulse_nms_median: 0.0047684524332218025
      energy_j_median: 180.37734173465935
mode:
  params:
    bdot_gain_scale: 5.0
    bdot_saturation: scale
  tuning:
    seeds:
    - 0
    - 31
    env_kwargs: {}
    success_tol: 0.05
    commit: 148408d
    date: 2026-12-18 17:52 UTC
    points:
    - bdot_gain_scale: 1.0
      bdot_saturation: scale
      success_rate: 1.0
      settle_s_median: 8042.75
      settle_s_p95: 10483.425
      wheel_energy_j_median: 2581.4006980686436
      energy_j_median: 2581.4006980686436
    - bdot_gain_scale: 3.0
      bdot_saturation: scale
      success_rate: 1.0
      settle_s_median: 4043.75
      settle_s_p95: 5549.325
      wheel_energy_j_median: 1511.3394779120254
      energy_j_median: 1511.3394779120254
    - bdot_gain_scale: 4.0
      bdot_saturation: scale
      success_rate: 1.0
      settle_s_median: 3828.5
      settle_s_p95: 5367.925
      wheel_energy_j_median: 1550.6559127477105
      energy_j_median: 1550.6559127477105
    - bdot_gain_scale: 5.0
      bdot_saturation: scale
      success_rate: 1.0
      settle_s_median: 3539.25
      settle_s_p95: 5151.15
      wheel_energy_j_median: 1559.9690620327099
      energy_j_median: 1559.9690620327099
    - bdot_gain_scale: 7.0
      bdot_saturation: scale
      success_rate: 1.0
      settle_s_median: 3930.5
      settle_s_p95: 5462.375
      wheel_energy_j_median: 1637.4381634169897
      energy_j_median: 1637.4381634169897
    - bdot_gain_scale: 1.0
      bdot_saturation: clip
      success_rate: 1.0
      settle_s_median: 8042.75
      settle_s_p95: 10446.025
      wheel_energy_j_median: 2578.7880040793953
      energy_j_median: 2578.7880040793953
    - bdot_gain_scale: 3.0
      bdot_saturation: clip
      success_rate: 1.0
      settle_s_median: 3893.75
      settle_s_p95: 5771.55
      wheel_energy_j_median: 1530.5679353777064
      energy_j_median: 1530.5679353777064
    - bdot_gain_scale: 4.0
      bdot_saturation: clip
      success_rate: 1.0
      settle_s_median: 3822.75
      settle_s_p95: 5271.575
      wheel_energy_j_median: 1598.3836098017969
      energy_j_median: 1598.3836098017969
    - bdot_gain_scale: 5.0
      bdot_saturation: clip
      success_rate: 1.0
      settle_s_median: 3546.75
      settle_s_p95: 5285.675
      wheel_energy_j_median: 1501.0220668793268
      energy_j_median: 1501.0220668793268
    - bdot_gain_scale: 7.0
      bdot_saturation: clip
      success_rate: 1.0
      settle_s_median: 3700.25
      settle_s_p95: 5708.5
      wheel_energy_j_median: 1694.6484044900865
      energy_j_median: 1694.6484044900865

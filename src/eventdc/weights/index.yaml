format: eventdc-weights-index
version: 1
weights:
  dyspn-cpu:
    file: dyspn-cpu.pt
    model: dyspn-cpu
    overrides: {}
    params: 1026839
    size_bytes: 4177359
    sha256: 28aa46f25a661d099d691fde1c64a281ee3017a0a75c0606bade6bfa91acfa20
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v2 seed 0, 2000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-17'
    trained:
      command: python benchmarks/cpu_bench.py train --only dyspn-cpu --steps 2000
        --seed 0  (= eventdc train --config configs/cpu-bench/dyspn-cpu.yaml train.steps=2000
        seed=0)
      source: /work/main/runs/cpu-bench/dyspn-cpu/checkpoints/last.pt
      config_name: cpu-bench-dyspn-cpu
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 2000
      ema: false
      git: d01144b660eed205ace59db8b7d9287821e22c2c
      time: '2026-12-17T01:12:59Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only dyspn-cpu --steps 2000 --seed
        0
      all:
        rmse_mm: 2928.581503322446
        mae_mm: 1002.1977326884806
        irmse_per_km: 27.774633332479258
        imae_per_km: 10.297720523478718
        rel: 0.08121515322176903
        sq_rel: 0.11277851305418092
        silog: 0.16644857786581396
        log_mae: 0.06912743094919685
        log_rmse: 0.1677265470750138
        delta_1_05: 72.4267451761304
        delta_1_10: 82.78056139612738
        delta_1_15: 87.73304984603244
        delta_1_25: 92.49907238724819
        num_images: 400
      dynamic:
        rmse_mm: 4470.457943209658
        mae_mm: 1468.8198621499714
        irmse_per_km: 45.93277419261497
        imae_per_km: 22.964323881489882
        rel: 0.20228629796896175
        sq_rel: 0.5604753630892109
        silog: 0.2649900291902182
        log_mae: 0.12272000320610107
        log_rmse: 0.28698634081050817
        delta_1_05: 70.66544365844327
        delta_1_10: 77.88310487013695
        delta_1_15: 81.8121184946224
        delta_1_25: 86.27649108766168
        num_images: 400
      static:
        rmse_mm: 2818.044073549899
        mae_mm: 1011.1832774560639
        irmse_per_km: 17.701783229088704
        imae_per_km: 7.276494413740903
        rel: 0.06055529289859586
        sq_rel: 0.03581318415909279
        silog: 0.13433049362556881
        log_mae: 0.05990179407399024
        log_rmse: 0.13610369018999727
        delta_1_05: 73.38058579183645
        delta_1_10: 83.96176728895487
        delta_1_15: 88.90251507889796
        delta_1_25: 93.55891394620124
        num_images: 400
  eventdc-tiny:
    file: eventdc-tiny.pt
    model: eventdc-tiny
    overrides: {}
    params: 911759
    size_bytes: 3782063
    sha256: 0bd12508db49efc80c496fc3e8dd9a8eb85a74ee7648a2b8947dad1e0f86984e
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v2 seed 0, 2000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-17'
    trained:
      command: python benchmarks/cpu_bench.py train --only eventdc-tiny --steps 2000
        --seed 0  (= eventdc train --config configs/cpu-bench/eventdc-tiny.yaml train.steps=2000
        seed=0)
      source: /work/main/runs/cpu-bench/eventdc-tiny/checkpoints/last.pt
      config_name: cpu-bench-eventdc-tiny
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 2000
      ema: false
      git: d01144b660eed205ace59db8b7d9287821e22c2c
      time: '2026-12-16T23:55:26Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny --steps 2000
        --seed 0
      all:
        rmse_mm: 3371.034547062739
        mae_mm: 1213.5316634135222
        irmse_per_km: 23.70069499282045
        imae_per_km: 8.193620064031808
        rel: 0.08188935343251715
        sq_rel: 0.11302053165643104
        silog: 0.16963470636644004
        log_mae: 0.06906067913807704
        log_rmse: 0.17147783158603583
        delta_1_05: 73.41629968463747
        delta_1_10: 82.62643351442983
        delta_1_15: 87.44080233042529
        delta_1_25: 92.1940355940114
        num_images: 400
      dynamic:
        rmse_mm: 4123.077049982905
        mae_mm: 1495.543597595441
        irmse_per_km: 40.57361047669281
        imae_per_km: 18.48215630525942
        rel: 0.17960370629815864
        sq_rel: 0.4022621452529807
        silog: 0.2424891202542994
        log_mae: 0.11471362462106122
        log_rmse: 0.26447274074539456
        delta_1_05: 71.47138905721536
        delta_1_10: 79.35622028250404
        delta_1_15: 82.94027164263865
        delta_1_25: 86.75994204052395
        num_images: 400
      static:
        rmse_mm: 3346.5787364762987
        mae_mm: 1255.8970903784054
        irmse_per_km: 14.9904461293447
        imae_per_km: 5.8641131871977255
        rel: 0.06420794835563494
        sq_rel: 0.054059074967996876
        silog: 0.1434064088338175
        log_mae: 0.061891531331940725
        log_rmse: 0.1454629888897871
        delta_1_05: 73.18875523298605
        delta_1_10: 82.85979016958359
        delta_1_15: 87.96782231274302
        delta_1_25: 92.98126207446423
        num_images: 400
  eventdc-tiny-no-events:
    file: eventdc-tiny-no-events.pt
    model: eventdc-tiny
    overrides:
      use_events: false
    params: 623351
    size_bytes: 2595825
    sha256: b4319cc43211eff8160b4a60bde268f4ba05f847648a7e811dd608e447357325
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v2 seed 0, 2000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-17'
    trained:
      command: python benchmarks/cpu_bench.py train --only eventdc-tiny-no-events
        --steps 2000 --seed 0  (= eventdc train --config configs/cpu-bench/eventdc-tiny-no-events.yaml
        train.steps=2000 seed=0)
      source: /work/main/runs/cpu-bench/eventdc-tiny-no-events/checkpoints/last.pt
      config_name: cpu-bench-eventdc-tiny-no-events
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 2000
      ema: false
      git: d01144b660eed205ace59db8b7d9287821e22c2c
      time: '2026-12-17T00:08:28Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny-no-events --steps
        2000 --seed 0
      all:
        rmse_mm: 3479.5735011365923
        mae_mm: 1252.6039484899645
        irmse_per_km: 24.251722053293346
        imae_per_km: 8.274238638213427
        rel: 0.08576714360597293
        sq_rel: 0.1562741060423138
        silog: 0.1712550673456837
        log_mae: 0.0700263084600077
        log_rmse: 0.17334855445249683
        delta_1_05: 74.10066650436828
        delta_1_10: 82.41032605001811
        delta_1_15: 86.98143304149554
        delta_1_25: 91.72389345687138
        num_images: 400
      dynamic:
        rmse_mm: 4068.0587055802753
        mae_mm: 1464.9937081942135
        irmse_per_km: 40.71982567099911
        imae_per_km: 18.12176181965155
        rel: 0.17778348562333604
        sq_rel: 0.40839031170864365
        silog: 0.24266788757276855
        log_mae: 0.11197028024888386
        log_rmse: 0.26356596070272265
        delta_1_05: 73.2752984967932
        delta_1_10: 80.13779283988673
        delta_1_15: 83.26617369266329
        delta_1_25: 86.7928062180746
        num_images: 400
      static:
        rmse_mm: 3495.72872864517
        mae_mm: 1307.7586612150722
        irmse_per_km: 15.318128466172569
        imae_per_km: 6.0106333387366115
        rel: 0.06865068312486555
        sq_rel: 0.09601438544279033
        silog: 0.1459524942767685
        log_mae: 0.06342350254893615
        log_rmse: 0.14822519416666835
        delta_1_05: 73.76319309757969
        delta_1_10: 82.52827541064008
        delta_1_15: 87.41474832070537
        delta_1_25: 92.41789846709463
        num_images: 400
  ognidc-cpu:
    file: ognidc-cpu.pt
    model: ognidc-cpu
    overrides: {}
    params: 1036135
    size_bytes: 4218795
    sha256: f174b4cf8aea1d075edc6bbb29d8a8331783120a3cd478c4aee73c71c74e7c69
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v2 seed 0, 2000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-17'
    trained:
      command: python benchmarks/cpu_bench.py train --only ognidc-cpu --steps 2000
        --seed 0  (= eventdc train --config configs/cpu-bench/ognidc-cpu.yaml train.steps=2000
        seed=0)
      source: /work/main/runs/cpu-bench/ognidc-cpu/checkpoints/last.pt
      config_name: cpu-bench-ognidc-cpu
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 2000
      ema: false
      git: d01144b660eed205ace59db8b7d9287821e22c2c+dirty
      time: '2026-12-17T01:23:31Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only ognidc-cpu --steps 2000
        --seed 0
      all:
        rmse_mm: 2874.7304922067015
        mae_mm: 1122.4318379189783
        irmse_per_km: 2333.694380881727
        imae_per_km: 115.6592493577877
        rel: 0.08259007831880806
        sq_rel: 0.06823351152095493
        silog: 0.16513227229849126
        log_mae: 0.07446660273808053
        log_rmse: 0.16681921484293508
        delta_1_05: 68.18960903598068
        delta_1_10: 80.9760809519545
        delta_1_15: 86.63011247544546
        delta_1_25: 92.01637034519631
        num_images: 400
      dynamic:
        rmse_mm: 4112.378429742338
        mae_mm: 2031.2259477158286
        irmse_per_km: 1619.6711783402213
        imae_per_km: 103.62147601853127
        rel: 0.2213548800936486
        sq_rel: 0.32514883619032164
        silog: 0.2598348867875349
        log_mae: 0.15879337364627924
        log_rmse: 0.28837240043731005
        delta_1_05: 49.47362000123067
        delta_1_10: 65.61939562407065
        delta_1_15: 72.73868261851132
        delta_1_25: 80.19352798817336
        num_images: 400
      static:
        rmse_mm: 2835.4818068651493
        mae_mm: 1118.142328820907
        irmse_per_km: 1699.290634268214
        imae_per_km: 98.5508556842699
        rel: 0.060948774094362675
        sq_rel: 0.025059247353122767
        silog: 0.12994355806005986
        log_mae: 0.06181871682660928
        log_rmse: 0.13244979009282032
        delta_1_05: 70.54287785259383
        delta_1_10: 82.84545544379321
        delta_1_15: 88.3937043547924
        delta_1_25: 93.6692077135711
        num_images: 400

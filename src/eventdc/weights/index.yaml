format: eventdc-weights-index
version: 1
weights:
  eventdc-tiny:
    file: eventdc-tiny.pt
    model: eventdc-tiny
    overrides: {}
    params: 914450
    size_bytes: 3801967
    sha256: 04fd22361e8160a1a9ed3e2355b606cd75af9837d582d04363287481d1e986ae
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v3 seed 0, 8000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-24'
    trained:
      command: python benchmarks/cpu_bench.py train --only eventdc-tiny --steps 8000
        --seed 0  (= eventdc train --config configs/cpu-bench/eventdc-tiny.yaml train.steps=8000
        seed=0)
      source: /work/main/runs/cpu-bench/eventdc-tiny.steps8000/checkpoints/last.pt
      config_name: cpu-bench-eventdc-tiny.steps8000
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 8000
      ema: false
      git: 59456625c0be72dbf892abd12ff8a84783ea637c+dirty
      time: '2026-12-24T08:45:43Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny --steps 8000
        --seed 0
      all:
        rmse_mm: 2959.6223321980756
        mae_mm: 1074.9307210415448
        irmse_per_km: 20.806730928490328
        imae_per_km: 8.376247775794925
        rel: 0.07003404221630652
        sq_rel: 0.05685944746104885
        silog: 0.1448729618234888
        log_mae: 0.06408269689581607
        log_rmse: 0.14575176007883794
        delta_1_05: 72.17090787265823
        delta_1_10: 84.91223977303406
        delta_1_15: 89.79314928523992
        delta_1_25: 93.93919186537862
        num_images: 400
      dynamic:
        rmse_mm: 3260.072306755834
        mae_mm: 1235.7895267745462
        irmse_per_km: 29.61088626494758
        imae_per_km: 14.263016486358037
        rel: 0.12088635797292221
        sq_rel: 0.21132190628054703
        silog: 0.18180932856493784
        log_mae: 0.08739069824560479
        log_rmse: 0.19210907544394082
        delta_1_05: 71.79604696946123
        delta_1_10: 83.1244893111829
        delta_1_15: 87.31425744256144
        delta_1_25: 90.90583163003372
        num_images: 400
      static:
        rmse_mm: 3023.1677858491194
        mae_mm: 1147.159059041397
        irmse_per_km: 15.858403660656668
        imae_per_km: 6.907338439801492
        rel: 0.06255965468478245
        sq_rel: 0.028633538204794154
        silog: 0.13376092325149125
        log_mae: 0.061609931263223644
        log_rmse: 0.13480850125361699
        delta_1_05: 71.44041758993595
        delta_1_10: 84.80162244168882
        delta_1_15: 89.92305937277499
        delta_1_25: 94.2359709733971
        num_images: 400
  eventdc-tiny-no-events:
    file: eventdc-tiny-no-events.pt
    model: eventdc-tiny
    overrides:
      use_events: false
    params: 625274
    size_bytes: 2612657
    sha256: 0957167a7c283ba30652e8396052d09ef53c5effa291487ed69b184f5fe301a9
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v3 seed 0, 8000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-24'
    trained:
      command: python benchmarks/cpu_bench.py train --only eventdc-tiny-no-events
        --steps 8000 --seed 0  (= eventdc train --config configs/cpu-bench/eventdc-tiny-no-events.yaml
        train.steps=8000 seed=0)
      source: /work/main/runs/cpu-bench/eventdc-tiny-no-events.steps8000/checkpoints/last.pt
      config_name: cpu-bench-eventdc-tiny-no-events.steps8000
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 8000
      ema: false
      git: 59456625c0be72dbf892abd12ff8a84783ea637c+dirty
      time: '2026-12-24T08:39:32Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny-no-events --steps
        8000 --seed 0
      all:
        rmse_mm: 3029.614641408176
        mae_mm: 1108.0424766300896
        irmse_per_km: 21.678946731313367
        imae_per_km: 8.414838558176324
        rel: 0.0727843890967093
        sq_rel: 0.06997886224992894
        silog: 0.14883527062987434
        log_mae: 0.0655905005388363
        log_rmse: 0.14980676464597414
        delta_1_05: 72.88217894135904
        delta_1_10: 84.25871919098647
        delta_1_15: 89.0350759324681
        delta_1_25: 93.4872776498559
        num_images: 400
      dynamic:
        rmse_mm: 3665.241271543789
        mae_mm: 1436.9933612088414
        irmse_per_km: 34.4614302683158
        imae_per_km: 16.786855767739134
        rel: 0.14955843121700438
        sq_rel: 0.29915150406968183
        silog: 0.20836198508749376
        log_mae: 0.10257530461752122
        log_rmse: 0.22291880136537454
        delta_1_05: 69.82603355666518
        delta_1_10: 80.41949438406319
        delta_1_15: 84.52957373162533
        delta_1_25: 88.62022509954102
        num_images: 400
      static:
        rmse_mm: 3049.7570485944552
        mae_mm: 1166.522426750118
        irmse_per_km: 15.157768311401366
        imae_per_km: 6.628018259180035
        rel: 0.06195881950296246
        sq_rel: 0.03084941001295949
        silog: 0.1315082673219586
        log_mae: 0.06151490904880091
        log_rmse: 0.13296456747810909
        delta_1_05: 72.37521083111032
        delta_1_10: 84.24928927947113
        delta_1_15: 89.31059721640332
        delta_1_25: 93.9853341773988
        num_images: 400
  nlspn-cpu:
    file: nlspn-cpu.pt
    model: nlspn-cpu
    overrides: {}
    params: 1009087
    size_bytes: 4106600
    sha256: 7365be6f7562d2bd0e71f6a0dd6887444da7fc5135399c2f53d4f3a0aabb3fba
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v2 seed 0, 2000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-17'
    trained:
      command: python benchmarks/cpu_bench.py train --only nlspn-cpu --steps 2000
        --seed 0  (= eventdc train --config configs/cpu-bench/nlspn-cpu.yaml train.steps=2000
        seed=0)
      source: /work/main/runs/cpu-bench/nlspn-cpu/checkpoints/last.pt
      config_name: cpu-bench-nlspn-cpu
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 2000
      ema: false
      git: 0fbd8960514761ea741ed2dc1f76324fd303900b+dirty
      time: '2026-12-17T03:30:47Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only nlspn-cpu --steps 2000 --seed
        0
      all:
        rmse_mm: 2987.5484471134278
        mae_mm: 902.1355335621414
        irmse_per_km: 25.002480045318944
        imae_per_km: 8.590779196455236
        rel: 0.06891872058386576
        sq_rel: 0.10316567571797489
        silog: 0.15823500182022796
        log_mae: 0.05857753529164818
        log_rmse: 0.15939556471693872
        delta_1_05: 77.31742739877967
        delta_1_10: 86.80971582157254
        delta_1_15: 90.80688660697966
        delta_1_25: 94.29261868214213
        num_images: 400
      dynamic:
        rmse_mm: 4438.163658122599
        mae_mm: 1343.633028063662
        irmse_per_km: 38.83054547831246
        imae_per_km: 16.670520838042258
        rel: 0.16652379589309224
        sq_rel: 0.48644897519734315
        silog: 0.250472973405291
        log_mae: 0.09858643541818601
        log_rmse: 0.2663699132267304
        delta_1_05: 80.36121394145037
        delta_1_10: 85.1694138618454
        delta_1_15: 87.14004869014643
        delta_1_25: 89.38246172429075
        num_images: 400
      static:
        rmse_mm: 2874.6110576096667
        mae_mm: 913.1858865568765
        irmse_per_km: 17.874441532488323
        imae_per_km: 6.770687621196378
        rel: 0.05320906340548424
        sq_rel: 0.03551361111503747
        silog: 0.13140276350764313
        log_mae: 0.05278442800328646
        log_rmse: 0.13306951423534566
        delta_1_05: 76.93433242029396
        delta_1_10: 87.05958406381836
        delta_1_15: 91.31567614568344
        delta_1_25: 94.97332607483708
        num_images: 400
  ognidc-cpu:
    file: ognidc-cpu.pt
    model: ognidc-cpu
    overrides: {}
    params: 1036135
    size_bytes: 4218795
    sha256: 2b0062aeadbf60975080449808c4c23cc66f540328b242962765d81d8d4d2025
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

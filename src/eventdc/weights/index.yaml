format: eventdc-weights-index
version: 1
weights:
  eventdc-tiny:
    file: eventdc-tiny.pt
    model: eventdc-tiny
    overrides: {}
    params: 912144
    size_bytes: 3783663
    sha256: 228686d6473d8be435a564436df2a5bd3ca112970ed98170d09fc01e4803c080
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
      git: e722515cbcfc30c932296ac2ea9db3ae4673998f+dirty
      time: '2026-12-17T06:06:21Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny --steps 2000
        --seed 0
      all:
        rmse_mm: 3402.908985376996
        mae_mm: 1242.8339629130878
        irmse_per_km: 22.001649883768778
        imae_per_km: 8.037706504688972
        rel: 0.08031248829357818
        sq_rel: 0.1115877441798596
        silog: 0.1660856061309201
        log_mae: 0.06892257197409142
        log_rmse: 0.16761229794765878
        delta_1_05: 73.89700307100172
        delta_1_10: 82.70308416307651
        delta_1_15: 87.40363835826429
        delta_1_25: 92.30540400403359
        num_images: 400
      dynamic:
        rmse_mm: 3899.35673458793
        mae_mm: 1491.9908543761974
        irmse_per_km: 33.9729155696189
        imae_per_km: 15.86893827252353
        rel: 0.15254784347571632
        sq_rel: 0.3159863299824001
        silog: 0.21962051124528287
        log_mae: 0.10341327111965384
        log_rmse: 0.23217151753319995
        delta_1_05: 72.64609880222675
        delta_1_10: 81.4215470372509
        delta_1_15: 84.86398099675112
        delta_1_25: 88.4718750623287
        num_images: 400
      static:
        rmse_mm: 3429.801852357943
        mae_mm: 1308.0440682015435
        irmse_per_km: 15.65523134867414
        imae_per_km: 6.124894134190988
        rel: 0.06814794893242024
        sq_rel: 0.06832880698443615
        silog: 0.1487795645039449
        log_mae: 0.06430471541575955
        log_rmse: 0.1507285294680953
        delta_1_05: 73.4719056509187
        delta_1_10: 82.47792344327925
        delta_1_15: 87.47879711511119
        delta_1_25: 92.6955872271989
        num_images: 400
  eventdc-tiny-no-events:
    file: eventdc-tiny-no-events.pt
    model: eventdc-tiny
    overrides:
      use_events: false
    params: 623736
    size_bytes: 2597425
    sha256: b99acb61dc12e4201c7f03da06e304faea2cb5b24487d4a2cbed2ee49963c0aa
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
      git: e722515cbcfc30c932296ac2ea9db3ae4673998f+dirty
      time: '2026-12-17T06:05:30Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny-no-events --steps
        2000 --seed 0
      all:
        rmse_mm: 3450.9452636766973
        mae_mm: 1268.1351804970984
        irmse_per_km: 23.008882640625988
        imae_per_km: 8.359990695776496
        rel: 0.08460336917644817
        sq_rel: 0.14988320186272802
        silog: 0.1698303591047631
        log_mae: 0.07096269011070247
        log_rmse: 0.17167168692808482
        delta_1_05: 73.97474004588963
        delta_1_10: 82.34614371746095
        delta_1_15: 86.88800090256724
        delta_1_25: 91.7034760549855
        num_images: 400
      dynamic:
        rmse_mm: 3942.613578552089
        mae_mm: 1527.3623416948894
        irmse_per_km: 35.50752332358413
        imae_per_km: 16.982654985752287
        rel: 0.16191472115127803
        sq_rel: 0.33786541583711277
        silog: 0.22320065732105937
        log_mae: 0.10832498871109662
        log_rmse: 0.23774982020694452
        delta_1_05: 72.35108061535934
        delta_1_10: 80.85763172648568
        delta_1_15: 84.17885899758735
        delta_1_25: 87.7689833983857
        num_images: 400
      static:
        rmse_mm: 3467.8517049786087
        mae_mm: 1323.0359321008143
        irmse_per_km: 15.764636237273084
        imae_per_km: 6.18417087984927
        rel: 0.06938863444425201
        sq_rel: 0.09924109109998015
        silog: 0.1486582463536049
        log_mae: 0.06485286855807472
        log_rmse: 0.15089660511101619
        delta_1_05: 73.66147924506623
        delta_1_10: 82.30071728520029
        delta_1_15: 87.14892288067736
        delta_1_25: 92.26277511101209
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

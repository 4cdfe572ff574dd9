format: eventdc-weights-index
version: 1
weights:
  eventdc-tiny:
    file: eventdc-tiny.pt
    model: eventdc-tiny
    overrides:
      deskew_max_px: 16
      guide_rays: true
      guide_event_time: true
    params: 914450
    size_bytes: 3796719
    sha256: 0d970e1d70d6d24eaa186defe9e6617839ed3c4467b40a052abc5418ac88ad15
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v3 seed 0, 4000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-24'
    trained:
      command: python benchmarks/cpu_bench.py train --only eventdc-tiny --steps 4000
        --seed 0  (= eventdc train --config configs/cpu-bench/eventdc-tiny.yaml train.steps=4000
        seed=0)
      source: /work/main/runs/cpu-bench/eventdc-tiny.steps4000/checkpoints/last.pt
      config_name: design-eventdc-tiny-deskew-rays-event-time-4k
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 4000
      ema: false
      git: af0ee2c60f04c98d6a92ca218da32c0cc312bb9b+dirty
      time: '2026-12-24T05:32:45Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny --steps 4000
        --seed 0
      all:
        rmse_mm: 3240.155900843967
        mae_mm: 1237.854979320915
        irmse_per_km: 23.368819195382642
        imae_per_km: 9.403695241277878
        rel: 0.08245939379700205
        sq_rel: 0.07308514715659613
        silog: 0.16166763886400262
        log_mae: 0.07388324108898256
        log_rmse: 0.16321218479017488
        delta_1_05: 69.99359778129377
        delta_1_10: 82.10539557228866
        delta_1_15: 87.18561891153222
        delta_1_25: 92.02563717724574
        num_images: 400
      dynamic:
        rmse_mm: 3473.1418245578593
        mae_mm: 1362.072757062204
        irmse_per_km: 34.74865693718609
        imae_per_km: 16.866166557365986
        rel: 0.1454306688400001
        sq_rel: 0.2535535031287976
        silog: 0.2047075922787311
        log_mae: 0.10213920719628021
        log_rmse: 0.2190161685915048
        delta_1_05: 69.82199723613526
        delta_1_10: 81.21183220528755
        delta_1_15: 85.50188257152577
        delta_1_25: 89.00245341578204
        num_images: 400
      static:
        rmse_mm: 3317.2142881928276
        mae_mm: 1313.3714627890504
        irmse_per_km: 16.460842020027677
        imae_per_km: 7.390411636389949
        rel: 0.07098289946025613
        sq_rel: 0.04037871528815069
        silog: 0.1446709110872148
        log_mae: 0.06931384272657548
        log_rmse: 0.14642709993844666
        delta_1_05: 69.3263672623266
        delta_1_10: 81.9654275584076
        delta_1_15: 87.28064229594128
        delta_1_25: 92.46914753782755
        num_images: 400
  eventdc-tiny-no-events:
    file: eventdc-tiny-no-events.pt
    model: eventdc-tiny
    overrides:
      deskew_max_px: 16
      guide_rays: true
      use_events: false
    params: 625274
    size_bytes: 2607345
    sha256: f084919744dd08fbbf7a9c317fb4db3300d8ce079fa78b19a1c7c9005821ec07
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v3 seed 0, 4000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-24'
    trained:
      command: python benchmarks/cpu_bench.py train --only eventdc-tiny-no-events
        --steps 4000 --seed 0  (= eventdc train --config configs/cpu-bench/eventdc-tiny-no-events.yaml
        train.steps=4000 seed=0)
      source: /work/main/runs/cpu-bench/eventdc-tiny-no-events.steps4000/checkpoints/last.pt
      config_name: design-eventdc-tiny-deskew-rays-no-events-4k
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 4000
      ema: false
      git: a4d84314fe98a8e3e27e1e4fb7b60f4bc519aa09+dirty
      time: '2026-12-24T06:18:20Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny-no-events --steps
        4000 --seed 0
      all:
        rmse_mm: 3347.073719894269
        mae_mm: 1277.509549228916
        irmse_per_km: 24.01527861561975
        imae_per_km: 9.75205739227389
        rel: 0.08775572505388725
        sq_rel: 0.10673467683138264
        silog: 0.16749578842700447
        log_mae: 0.07671392153918105
        log_rmse: 0.16929478366463588
        delta_1_05: 69.56429167867277
        delta_1_10: 81.70153425762446
        delta_1_15: 86.72613389517599
        delta_1_25: 91.66426635804079
        num_images: 400
      dynamic:
        rmse_mm: 3694.3529638158097
        mae_mm: 1415.5287875985232
        irmse_per_km: 35.56210022681281
        imae_per_km: 17.142006836031833
        rel: 0.15964631987017958
        sq_rel: 0.34566485341857417
        silog: 0.21646837038695335
        log_mae: 0.10631789878762271
        log_rmse: 0.2317276369201734
        delta_1_05: 72.15955343045202
        delta_1_10: 81.66187370937133
        delta_1_15: 84.86907670137441
        delta_1_25: 88.13494629083107
        num_images: 400
      static:
        rmse_mm: 3390.4300752618915
        mae_mm: 1344.5950407600892
        irmse_per_km: 16.944445937422586
        imae_per_km: 7.68153114547595
        rel: 0.07302953264306362
        sq_rel: 0.051363029659831326
        silog: 0.14764944803139957
        log_mae: 0.07140224954539998
        log_rmse: 0.1498227682310483
        delta_1_05: 68.74309992502923
        delta_1_10: 81.56067464175403
        delta_1_15: 86.95021908483746
        delta_1_25: 92.20749101153297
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

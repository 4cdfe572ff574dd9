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
    size_bytes: 3802159
    sha256: 8098a34819afff4a89eeb09c635a114da02f6d092c24d2048809fdbf728d9cd2
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v3 seed 0, 8000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-25'
    trained:
      command: python benchmarks/cpu_bench.py train --only eventdc-tiny --steps 8000
        --seed 0  (= eventdc train --config configs/cpu-bench/eventdc-tiny.yaml train.steps=8000
        seed=0)
      source: /work/main/runs/cpu-bench/eventdc-tiny.steps8000/checkpoints/last.pt
      config_name: design-eventdc-tiny-deskew-rays-event-time-w03-8k
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 8000
      ema: false
      git: 325ef981b4326c89859fb1a4a2405c80d4cd05da
      time: '2026-12-25T01:45:53Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny --steps 8000
        --seed 0
      all:
        rmse_mm: 2766.93242100521
        mae_mm: 938.9773679557766
        irmse_per_km: 19.23157025661307
        imae_per_km: 7.348146138571087
        rel: 0.059178779339248706
        sq_rel: 0.04351509359549468
        silog: 0.12896897007746597
        log_mae: 0.055301450131662405
        log_rmse: 0.12959851758048152
        delta_1_05: 75.40563896984486
        delta_1_10: 86.92482287194852
        delta_1_15: 91.4626737836893
        delta_1_25: 95.1625898244525
        num_images: 400
      dynamic:
        rmse_mm: 3285.9150143907013
        mae_mm: 1242.4548368243775
        irmse_per_km: 30.24051567629978
        imae_per_km: 14.81726641777289
        rel: 0.11931577286682254
        sq_rel: 0.2150673302806476
        silog: 0.1795855257042954
        log_mae: 0.08769259553668521
        log_rmse: 0.18906450315173376
        delta_1_05: 71.89212073245717
        delta_1_10: 83.03574156766904
        delta_1_15: 87.16344909068826
        delta_1_25: 90.75934871246207
        num_images: 400
      static:
        rmse_mm: 2820.755708145545
        mae_mm: 996.0865644719446
        irmse_per_km: 13.264653463777709
        imae_per_km: 5.618101848293971
        rel: 0.05214445500916055
        sq_rel: 0.022147298659446736
        silog: 0.11733002258465029
        log_mae: 0.05199597431640507
        log_rmse: 0.11811162583231562
        delta_1_05: 75.1915414097913
        delta_1_10: 87.09740805731494
        delta_1_15: 91.82408354631981
        delta_1_25: 95.62244451363522
        num_images: 400
  eventdc-tiny-no-events:
    file: eventdc-tiny-no-events.pt
    model: eventdc-tiny
    overrides:
      deskew_max_px: 16
      guide_rays: true
      use_events: false
    params: 625274
    size_bytes: 2612785
    sha256: 8c4f428ec124f8c2ee53d9af0b549c6b7da6efffa351c8483669e2558011589a
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v3 seed 0, 8000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-25'
    trained:
      command: python benchmarks/cpu_bench.py train --only eventdc-tiny-no-events
        --steps 8000 --seed 0  (= eventdc train --config configs/cpu-bench/eventdc-tiny-no-events.yaml
        train.steps=8000 seed=0)
      source: /work/main/runs/cpu-bench/eventdc-tiny-no-events.steps8000/checkpoints/last.pt
      config_name: design-eventdc-tiny-deskew-rays-no-events-w03-8k
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 8000
      ema: false
      git: 09de711b4ee70d80a09e1612de4194b19c35da59
      time: '2026-12-25T02:33:27Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny-no-events --steps
        8000 --seed 0
      all:
        rmse_mm: 2889.8168204171047
        mae_mm: 1004.1864496245571
        irmse_per_km: 21.128629632174743
        imae_per_km: 8.17933370268192
        rel: 0.07069060580083175
        sq_rel: 0.07733084058146995
        silog: 0.14243993746793776
        log_mae: 0.06130566138431588
        log_rmse: 0.14389680841544267
        delta_1_05: 73.95374746739635
        delta_1_10: 86.25552698225142
        delta_1_15: 90.7048796129572
        delta_1_25: 94.45153876747858
        num_images: 400
      dynamic:
        rmse_mm: 3783.598142803212
        mae_mm: 1473.4509454482518
        irmse_per_km: 33.74998880697719
        imae_per_km: 16.13017323553189
        rel: 0.1523969933840299
        sq_rel: 0.3271896296434918
        silog: 0.21225996334151215
        log_mae: 0.10199083201085239
        log_rmse: 0.22544322941125455
        delta_1_05: 72.25962440523853
        delta_1_10: 81.9814788984117
        delta_1_15: 85.52858401790431
        delta_1_25: 89.06294574337457
        num_images: 400
      static:
        rmse_mm: 2886.10553476515
        mae_mm: 1045.5211998410412
        irmse_per_km: 14.440813372612274
        imae_per_km: 6.383925591215137
        rel: 0.05872863978516052
        sq_rel: 0.03374512640353114
        silog: 0.12279846318814283
        log_mae: 0.05644516762898489
        log_rmse: 0.12415465709839267
        delta_1_05: 73.42769959896995
        delta_1_10: 86.41678464191888
        delta_1_15: 91.12895929742184
        delta_1_25: 95.02306972218801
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

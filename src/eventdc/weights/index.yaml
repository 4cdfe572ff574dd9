format: eventdc-weights-index
version: 1
weights:
  eventdc-tiny:
    file: eventdc-tiny.pt
    model: eventdc-tiny
    overrides:
      deskew_max_px: 16
      guide_rays: true
    params: 913682
    size_bytes: 3793327
    sha256: d6e1a3a14a784d54bfae3c7241033cc89048eae11340d76b7ea3812fd0991ee1
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v3 seed 0, 4000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-17'
    trained:
      command: python benchmarks/cpu_bench.py train --only eventdc-tiny --steps 4000
        --seed 0  (= eventdc train --config configs/cpu-bench/eventdc-tiny.yaml train.steps=4000
        seed=0)
      source: /work/main/runs/cpu-bench/eventdc-tiny.steps4000/checkpoints/last.pt
      config_name: design-eventdc-tiny-deskew-rays-4k
      data:
        dataset: eventdc
        root: data/cpu-bench/fullsyn-cpu
        representation:
          name: voxel
          num_bins: 5
      steps: 4000
      ema: false
      git: da604fe6abcb5dc899b1e5c11b0d9c5384f01369
      time: '2026-12-17T12:11:53Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny --steps 4000
        --seed 0
      all:
        rmse_mm: 3306.461671988496
        mae_mm: 1263.0138035447776
        irmse_per_km: 22.97065007459325
        imae_per_km: 9.334917442680478
        rel: 0.08527804099377971
        sq_rel: 0.08532537735090466
        silog: 0.16160640826282363
        log_mae: 0.07454374267823809
        log_rmse: 0.16319187867939916
        delta_1_05: 68.69867632741558
        delta_1_10: 81.12701078285102
        delta_1_15: 86.7284578957468
        delta_1_25: 91.9552382795402
        num_images: 400
      dynamic:
        rmse_mm: 3510.224088637967
        mae_mm: 1352.9065343749262
        irmse_per_km: 35.222293801332455
        imae_per_km: 17.293973257021992
        rel: 0.14761936351307398
        sq_rel: 0.28144200306661954
        silog: 0.20771737009240188
        log_mae: 0.10268877236991517
        log_rmse: 0.22246773528443264
        delta_1_05: 69.7560973109246
        delta_1_10: 80.6984454467814
        delta_1_15: 85.06538523846349
        delta_1_25: 88.66071973343163
        num_images: 400
      static:
        rmse_mm: 3385.7411568102193
        mae_mm: 1344.5822924025786
        irmse_per_km: 15.986172258340618
        imae_per_km: 7.323976606813265
        rel: 0.07426675705935208
        sq_rel: 0.04821721699866876
        silog: 0.1456355738597884
        log_mae: 0.07041237785025774
        log_rmse: 0.1473003528377504
        delta_1_05: 68.01872995435843
        delta_1_10: 80.9750308836864
        delta_1_15: 86.83297431900954
        delta_1_25: 92.38552044285136
        num_images: 400
  eventdc-tiny-no-events:
    file: eventdc-tiny-no-events.pt
    model: eventdc-tiny
    overrides:
      deskew_max_px: 16
      guide_rays: true
      use_events: false
    params: 625274
    size_bytes: 2607025
    sha256: 27405260689cb220adee6280170f89903410d544bd7b095862eb0d7066a8efe1
    demo: true
    notes: 'cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v3 seed 0, 4000 steps
      of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with
      blur, GT to 80 m'
    added: '2026-12-17'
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
      git: da604fe6abcb5dc899b1e5c11b0d9c5384f01369
      time: '2026-12-17T12:10:32Z'
    test_metrics:
      command: python benchmarks/cpu_bench.py eval --only eventdc-tiny-no-events --steps
        4000 --seed 0
      all:
        rmse_mm: 3306.805258689775
        mae_mm: 1244.6858892703358
        irmse_per_km: 24.331099783540857
        imae_per_km: 9.691543837154256
        rel: 0.08613512088649884
        sq_rel: 0.10490778964065633
        silog: 0.1665930177055218
        log_mae: 0.07523140910895183
        log_rmse: 0.16833015077150285
        delta_1_05: 70.16709325489931
        delta_1_10: 82.2362959690079
        delta_1_15: 87.21143634858967
        delta_1_25: 91.9224000735246
        num_images: 400
      dynamic:
        rmse_mm: 3727.438914186678
        mae_mm: 1431.9033211170106
        irmse_per_km: 37.517514862597466
        imae_per_km: 18.061752027081315
        rel: 0.1632099197931743
        sq_rel: 0.33493500638096735
        silog: 0.2223169580598292
        log_mae: 0.1092650028269131
        log_rmse: 0.23833451726816132
        delta_1_05: 71.70825529195379
        delta_1_10: 81.18327646098615
        delta_1_15: 84.55213085929883
        delta_1_25: 87.9226228417745
        num_images: 400
      static:
        rmse_mm: 3348.7649204800105
        mae_mm: 1306.7050666835185
        irmse_per_km: 16.51610837009971
        imae_per_km: 7.467586131452863
        rel: 0.07084175864704699
        sq_rel: 0.05484676036061294
        silog: 0.14411683057845484
        log_mae: 0.06926849126372803
        log_rmse: 0.1465200883904539
        delta_1_05: 69.3268462521609
        delta_1_10: 82.14926090325729
        delta_1_15: 87.50261768221391
        delta_1_25: 92.53583267018219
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

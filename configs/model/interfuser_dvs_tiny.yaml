# InterFuserDVS (RGB x4 + LiDAR + DVS x3), `tiny`: the same architecture sized to train on 2 CPU cores
# (>= 20 samples/s fwd+bwd+AdamW at batch 16, <= 30 ms per batch-1 forward; benchmarks/bench_model.py).
# Differences from *_paper.yaml and why: timm's smallest ResNet (test_resnet: deep stem, avg-down, Basic /
# Bottleneck blocks) slimmed further and cut after stage 3 (stride 16, so the 96 / 64 px views give 6x6 /
# 4x4 token grids like InterFuser's 7x7 / 4x4 at 224 / 128 px); D 128, 4 heads, 1 + 1 layers; 5 x 5
# density queries, each cell decoded from its query's feature by a shared per-cell MLP (400 per-cell queries
# cost ~10x the decoder); no dropout (its Bernoulli masks cost ~15 % of a CPU step).
# Sections: model, loss (+ the trainer's `train:`).
model:
  name: interfuser_dvs
  rig: tiny                            # nominal input sizes: configs/sensors/rig_tiny.yaml
  rgb_views: [front, left, right, focus]
  lidar: true
  dvs_views: [front, left, right]      # §3.7: one DVS per RGB camera
  rgb_backbone: test_resnet            # timm's tiny ResNet (ours: CPU budget; paper resnet50d)
  lidar_backbone: test_resnet
  dvs_backbone: test_resnet            # §4.2: = the RGB backbone, initialised from it
  rgb_stage: 3                         # stride 16
  lidar_stage: 3
  dvs_stage: 3
  backbone_stem_width: 8               # ours (test_resnet: 16)
  backbone_channels: [16, 32, 48, 64]  # ours (test_resnet: 32, 48, 48, 96); stage 3 Bottleneck -> 192 channels
  dvs_init: rgb                        # §3.7 Cross-Modal Transfer Initialization
  dvs_geometry: view                   # the RGB views' squares (front 96, sides 64 in tiny): ours, fewer DVS tokens
  pretrained: null
  embed_dim: 128                       # ours (paper D = 256, §4.2)
  heads: 4                             # ours (paper 8)
  enc_layers: 1                        # ours (paper 6): the batch-1 forward budget
  dec_layers: 1                        # ours (InterFuser 6)
  ffn_mult: 4                          # §4.2
  dropout: 0.0                         # ours (InterFuser 0.1)
  density_grid: 5                      # 5 x 5 queries, each owning a 4 x 4 patch of the 20 x 20 x 7 map (ours)
  density_hidden: 64                   # InterFuser's traffic_pred_head width
  density_cell_dim: 16                 # ours: tells the 16 cells of one query's 4 x 4 patch apart
  density_bev: 32                      # ours: LiDAR-BEV density path added to the query head (heads.py;
                                       # issue 13 A/B: vehicle P / R 0.04 / 0.5 -> 0.65 / 0.95 at 600 steps)
  gru_hidden: 64                       # InterFuser
  channels_last: true
loss:
  lambda_wp: 0.2                       # §3.10 / §4.2
  lambda_traffic: 0.5                  # §3.10 / §4.2 (density map, App. A L_map)
  lambda_cls: 0.1                      # §4.2
  light_weight: 1.0                    # App. A lambda_l (no value given: ours)
  stop_weight: 1.0                     # App. A lambda_s (ours)
  junction_weight: 1.0                 # App. A lambda_j (ours)
  waypoint_form: paper                 # App. A plain L1 sum | interfuser (decaying step weights)
  density_form: paper                  # App. A per-map balanced loss | interfuser (MVTL1Loss, batch-pooled)
  density_pos_threshold: 0.5           # labels are 0 / 1 (App. A indicator); InterFuser splits at 0.01
  speed_weight: 0.05                   # density_form interfuser only (InterFuser train.py)
  density_prob: bce                    # ours (App. A: l1): with App. A's per-map balance L1 marks every cell
  density_balance: pos_weight          # with P(object) > ~1 % an object; ours: one weighted BCE mean, p = 4P / (1 + 3P)
  density_pos_weight: 4.0              # w (ours)
  density_prob_weight: 20.0            # k (ours)

# InterFuserDVS (RGB x4 + LiDAR + DVS x3) at the paper's sizes (idvs.models.config.ModelConfig / LossConfig).
# Sections: model, loss (the trainer adds its own `train:` section; each loader reads only its section).
# Sources: §3.7 Feature Extraction and Fusion, §4.2 Implementation Details, App. A Loss Function Design,
# "InterFuser" = InterFuser's code where the paper is silent.
model:
  name: interfuser_dvs
  rig: paper                           # nominal input sizes: configs/sensors/rig_paper.yaml
  rgb_views: [front, left, right, focus]   # §3.2: three cameras + the front focus crop
  lidar: true
  dvs_views: [front, left, right]      # §3.7: one DVS per RGB camera
  rgb_backbone: resnet50d              # §3.7 "ResNet-26, ResNet-50"; InterFuser: resnet50d
  lidar_backbone: resnet18d            # InterFuser (the paper's "PointNet++ or similar" is a BEV 2-D CNN there too)
  dvs_backbone: resnet50d              # §4.2: = the RGB backbone, initialised from it
  rgb_stage: 4                         # stride 32: 224 px -> 7 x 7 tokens (InterFuser)
  lidar_stage: 4
  dvs_stage: 4
  backbone_stem_width: null            # timm defaults
  backbone_channels: null
  dvs_init: rgb                        # §3.7 Cross-Modal Transfer Initialization
  dvs_geometry: view                   # the RGB views' squares (front 224, sides 128), as InterFuser's images
  pretrained: null                     # a LOCAL .safetensors of ImageNet weights for the RGB backbone, if any
  embed_dim: 256                       # D, §4.2
  heads: 8                             # §4.2
  enc_layers: 6                        # §3.7 / §4.2
  dec_layers: 6                        # InterFuser
  ffn_mult: 4                          # §4.2
  dropout: 0.1                         # InterFuser
  density_grid: 20                     # 20 x 20 density queries, one per cell (InterFuser)
  density_hidden: 64                   # InterFuser's traffic_pred_head width
  density_cell_dim: 0                  # per-cell query features already (InterFuser)
  gru_hidden: 64                       # InterFuser's waypoint GRU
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

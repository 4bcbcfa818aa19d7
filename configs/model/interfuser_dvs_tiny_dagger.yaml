# interfuser_dvs_tiny fine-tuned on expert + DAgger data (issue 13; configs/train/tiny_dagger.yaml, --init-from the
# trained interfuser_dvs_tiny run): the same model; the heading channel learns box axes instead of directions
# (idvs.models.config.LossConfig.density_heading): with directions, 13 % of parked and 23 % of moving vehicle
# detections of interfuser_dvs_tiny were > 0.5 rad off on the validation routes, boxes turned across the lane.
#   idvs train --model interfuser_dvs --config tiny_dagger --data data/breadth_dagger --init-from RUN --out RUN2
extends: interfuser_dvs_tiny
loss:
  density_heading: axis                # ours (App. A: the heading; see LossConfig)

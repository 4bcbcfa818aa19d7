"""idvs_snn: the paper's §5 "Future Architecture" -- raw DVS events through a spiking network, fused in time
with the frame sensors by an Asynchronous Fusion Transformer.

    Sample.events (raw, per DVS view) + Sample.time_us
      --discretizer (T bins on the sensor clock, the last ending at the frame)--> (T, B, 2, H, W)
      --SEW-ResNet (multi-step LIF, spikingjelly; or snntorch's Leaky)--> spike maps (T, B, C, h, w)
      --AFT: event tokens per bin + source encoding (sensor type, camera pose, bin time) meet the RGB / LiDAR
             tokens of idvs's backbones and tokenizer in one attention--> memory
      --idvs's query decoder and heads--> ModelOutput --idvs's decode / controller / evaluator

Everything after the fusion (decoder, heads, losses, decoding to Perception, the trainer, the hybrid
controller, the evaluator) is imported from ``idvs``; ``idvs`` reaches this package only by name
(``idvs.models.registry.FAMILIES``, ``idvs.control.agent.AGENTS``).
"""

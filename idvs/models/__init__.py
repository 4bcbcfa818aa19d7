"""InterFuser / InterFuserDVS: config, backbones, tokens, encoder-decoder, heads, losses, decoding, profiling.

The public API the trainer, the agent and the CLI use:

    spec = load_model_config("interfuser_dvs_tiny")       # configs/model/<name>.yaml: .model, .loss sections
    model = build_model(spec.model)                       # InterFuser(nn.Module), or a registered family's
    out = model(batch)                                    # batch: idvs.data.dataset.Sample -> ModelOutput
    loss, terms = compute_losses(out, batch, spec.loss)   # total, {term: detached scalar}
    perception = to_perception(out, i)                    # -> idvs.control.perception.Perception
    report = init_from_checkpoint(model, state_dict)      # two-stage recipe: interfuser -> interfuser_dvs
    agent_model = fuse_for_inference(model)               # eval-only, Conv-BN folded (batch-1 latency)
"""

from idvs.models.backbones import CheckpointInit, init_from_checkpoint
from idvs.models.config import LossConfig, ModelConfig, ModelSpec, load_model_config, model_config_path
from idvs.models.decode import to_perception, to_perceptions
from idvs.models.interfuser import InterFuser, fuse_for_inference
from idvs.models.losses import compute_losses
from idvs.models.outputs import ModelOutput
from idvs.models.registry import build_model

__all__ = ["CheckpointInit", "InterFuser", "LossConfig", "ModelConfig", "ModelOutput", "ModelSpec", "build_model",
           "compute_losses", "fuse_for_inference", "init_from_checkpoint", "load_model_config", "model_config_path",
           "to_perception", "to_perceptions"]

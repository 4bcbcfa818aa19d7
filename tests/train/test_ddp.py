"""DDP on CPU (gloo, 2 spawned processes): averaged gradients = one process's gradients on the combined
batch; the full entry point runs under 2 processes with only rank 0 writing."""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path

import torch
import torch.multiprocessing as mp

from idvs.train.trainer import ResumableSampler, forward_backward, init_distributed, wrap_model
from tests.train.standin import StandInLossConfig, StandInModelConfig, build_standin, random_batch, standin_loss, take

N, GLOBAL_BATCH, WORLD = 8, 4, 2


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(fn, args: tuple) -> None:
    """WORLD processes running fn(rank, *args); fork: the children inherit the imports (a spawned child
    re-imports idvs.data, ~10 s on a loaded 2-core machine). Raises if one fails."""
    mp.start_processes(fn, args=args, nprocs=WORLD, join=True, start_method="fork")


def _env(rank: int, world: int, port: int) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), WORLD_SIZE=str(world), RANK=str(rank),
                      LOCAL_RANK=str(rank))
    torch.set_num_threads(1)


def _first_batch(rank: int, world: int) -> list[int]:
    s = ResumableSampler(list(range(N)), world, rank, seed=5)
    s.set_epoch(0)
    return list(s)[: GLOBAL_BATCH // world]


def _model() -> torch.nn.Module:
    torch.manual_seed(0)
    return build_standin(StandInModelConfig(dropout=0.0))


def _grad_worker(rank: int, world: int, port: int, out: str) -> None:
    _env(rank, world, port)
    ctx = init_distributed("cpu")
    try:
        model = wrap_model(_model(), ctx)
        idx = _first_batch(rank, world)
        forward_backward(model, take(random_batch(N, seed=1), idx), standin_loss, StandInLossConfig())
        grads = {n: p.grad.clone() for n, p in model.module.named_parameters()}
        torch.save({"idx": idx, "grads": grads}, Path(out) / f"rank{rank}.pt")
    finally:
        ctx.close()


def test_ddp_gradients_equal_single_process_on_the_combined_batch(tmp_path):
    _start(_grad_worker, (WORLD, _free_port(), str(tmp_path)))
    ranks = [torch.load(tmp_path / f"rank{r}.pt", weights_only=True) for r in range(WORLD)]
    combined = _first_batch(0, 1)
    assert sorted(ranks[0]["idx"] + ranks[1]["idx"]) == sorted(combined)  # the same frames, split over ranks
    model = _model()
    forward_backward(model, take(random_batch(N, seed=1), combined), standin_loss, StandInLossConfig())
    for n, p in model.named_parameters():
        assert torch.allclose(ranks[0]["grads"][n], p.grad, atol=1e-6, rtol=1e-5), n
        assert torch.equal(ranks[0]["grads"][n], ranks[1]["grads"][n]), n  # all-reduced: identical on all ranks


def _train_worker(rank: int, world: int, port: int, data: str, out: str) -> None:
    _env(rank, world, port)
    from idvs.train.trainer import train
    from tests.train.conftest import tiny_train_config
    from tests.train.standin import STANDIN

    s = train("standin", tiny_train_config(batch_size=4, epochs=1), data, out, progress=False, device="cpu",
              **STANDIN)
    Path(out, f"done{rank}.json").write_text(json.dumps({"world_size": s["world_size"], "steps": s["steps"]}))


def test_train_entry_point_under_two_processes(routes_data, tmp_path):
    run = tmp_path / "ddp"
    _start(_train_worker, (WORLD, _free_port(), str(routes_data), str(run)))
    for r in range(WORLD):
        assert json.loads((run / f"done{r}.json").read_text()) == {"world_size": 2, "steps": 2}
    summary = json.loads((run / "summary.json").read_text())
    assert summary["world_size"] == 2 and summary["steps"] == 2 and summary["val"]
    st = torch.load(run / "state.pt", weights_only=True)
    assert len(st["rng"]) == 2 and st["world_size"] == 2

"""Where bf16 autocast pays: ``train.bf16`` and ``eval.bf16`` resolve here.

bf16 convolutions are fast only where the hardware computes bf16: on an x86 CPU
with AMX or AVX512-BF16 (oneDNN's bf16 kernels) they ran 1.47x faster than fp32
here, while on an AVX2-only CPU (AMD EPYC Zen 2) oneDNN emulates them and the CPU
preset's encoder forward + backward took 13x longer (3.8 s against 0.29 s per
512 crops), so a training run fell to 30 env-steps/s. ``auto`` therefore means
bf16 where it is native and float32 elsewhere.
"""
from __future__ import annotations

import torch

from mosab.errors import ConfigError

def native_bf16(device: torch.device | str = "cpu") -> bool:
    """Whether ``device`` computes bf16 matmuls and convolutions in hardware."""
    device = torch.device(device)
    if device.type == "cuda":
        return bool(torch.cuda.is_available() and torch.cuda.is_bf16_supported())
    if device.type == "cpu":
        cpu = torch.cpu
        return bool(getattr(cpu, "_is_amx_tile_supported", lambda: False)()
                    or getattr(cpu, "_is_avx512_bf16_supported", lambda: False)())
    return False


def use_bf16(setting, device: torch.device | str = "cpu", key: str = "train.bf16") -> bool:
    """``setting`` (``auto``, true or false, as ``key`` gives it) resolved for ``device``."""
    if isinstance(setting, str) and setting.lower() in ("true", "false"):  # a YAML string, e.g. from an env var
        setting = setting.lower() == "true"
    if not (setting == "auto" or isinstance(setting, bool)):
        raise ConfigError(f"{key} must be auto, true or false, got {setting!r}")
    return native_bf16(device) if setting == "auto" else setting


def eval_bf16(eval_setting, checkpoint_setting, device: torch.device | str = "cpu") -> bool:
    """An evaluation's bf16: ``eval.bf16=auto`` keeps the checkpoint's training setting
    where the hardware computes bf16 and uses float32 elsewhere (an emulated bf16
    forward is ~10x slower and no closer to the trained weights); true / false force it."""
    if eval_setting == "auto":
        return use_bf16(checkpoint_setting, device) and native_bf16(device)
    return use_bf16(eval_setting, device, key="eval.bf16")

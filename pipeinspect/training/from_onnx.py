"""Rebuild trainable :class:`PipeNet` weights from one of its ONNX exports (to continue training).

The export folds every batch norm into the convolution before it (W' = γ/σ·W, b' = β − γμ/σ +
…), so the ONNX file holds one weight and one bias per convolution. The rebuilt network takes
W' as its convolution and sets each batch norm so that it maps W'x back to W'x + b': its
running statistics (m, s²) are those of W'x on a calibration batch and its affine part is
(γ = s, β = m + b'). Then the network computes the exported function in eval mode exactly and,
in train mode on data like the calibration batch, approximately, so training resumes from
where the export left off instead of from the folded scale being normalised away.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from pipeinspect.training.model import PipeNet


def _conv_bn_pairs(net: PipeNet) -> list[tuple[nn.Conv2d, nn.BatchNorm2d | None]]:
    """Every convolution in forward order, with the batch norm that follows it (None for the last head conv)."""
    convs: list[nn.Conv2d] = []
    hooks = [m.register_forward_hook(lambda mod, _i, _o: convs.append(mod)) for m in net.modules() if isinstance(m, nn.Conv2d)]
    with torch.no_grad():
        net.eval()(torch.zeros(1, 1, 64, 64))
    for h in hooks:
        h.remove()
    bn_after: dict[int, nn.BatchNorm2d] = {}
    mods = list(net.modules())
    for i, m in enumerate(mods):
        if isinstance(m, nn.Conv2d):
            nxt = next((x for x in mods[i + 1 :] if isinstance(x, (nn.Conv2d, nn.BatchNorm2d))), None)
            if isinstance(nxt, nn.BatchNorm2d) and nxt.num_features == m.out_channels:
                bn_after[id(m)] = nxt
    return [(c, bn_after.get(id(c))) for c in convs]


def pipenet_from_onnx(path: Path, calibration: NDArray[np.float32], width: int = 16) -> PipeNet:
    """A :class:`PipeNet` (batch norms restored, see the module docstring) from an ONNX export at ``path``.

    ``calibration``: [B, 1, H, W] normalised tiles like the training data.
    """
    import onnx
    from onnx import numpy_helper

    model = onnx.load(str(path))
    inits = {i.name: np.array(numpy_helper.to_array(i)) for i in model.graph.initializer}
    weights = []
    for node in model.graph.node:
        if node.op_type == "Conv":
            w = inits[node.input[1]]
            b = inits[node.input[2]] if len(node.input) > 2 else np.zeros(w.shape[0], np.float32)
            weights.append((w, b))
    net = PipeNet(width)
    pairs = _conv_bn_pairs(net)
    if len(pairs) != len(weights):
        raise ValueError(f"{path}: {len(weights)} convolutions in the graph, PipeNet(width={width}) has {len(pairs)}")
    with torch.no_grad():
        for (conv, bn), (w, b) in zip(pairs, weights, strict=True):
            if tuple(conv.weight.shape) != w.shape:
                raise ValueError(f"{path}: convolution shape {w.shape} where PipeNet has {tuple(conv.weight.shape)}")
            conv.weight.copy_(torch.from_numpy(w))
            if bn is None:
                assert conv.bias is not None
                conv.bias.copy_(torch.from_numpy(b))
            else:  # identity + b' for now: the exported function, to collect each conv's statistics
                assert bn.running_mean is not None and bn.running_var is not None
                bn.running_mean.zero_()
                bn.running_var.fill_(1.0 - bn.eps)
                bn.weight.fill_(1.0)
                bn.bias.copy_(torch.from_numpy(b))
        stats: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}
        hooks = []
        for conv, bn in pairs:
            if bn is not None:
                def hook(mod: nn.Module, _i: object, out: torch.Tensor) -> None:
                    stats[id(mod)] = (out.mean(dim=(0, 2, 3)), out.var(dim=(0, 2, 3), unbiased=False))
                hooks.append(conv.register_forward_hook(hook))
        net.eval()(torch.from_numpy(np.ascontiguousarray(calibration, dtype=np.float32)))
        for h in hooks:
            h.remove()
        for conv, bn in pairs:
            if bn is None:
                continue
            m, v = stats[id(conv)]
            v = v.clamp(min=1e-6)
            assert bn.running_mean is not None and bn.running_var is not None
            bn.running_mean.copy_(m)
            bn.running_var.copy_(v - bn.eps if bool((v > 2 * bn.eps).all()) else v)
            bn.weight.copy_(torch.sqrt(v))
            bn.bias.add_(m)
    return net

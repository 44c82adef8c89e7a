#!/usr/bin/env python3
"""Writes the tiny Qwen3 and Llama parity fixtures under tests/data/model/ (run: /usr/bin/python3 make_parity_fixture.py).

Reference: the forward pass of transformers' modeling_qwen3.py / modeling_llama.py (eager attention), transcribed
into plain PyTorch 1.13 from ../shared/research/cpp_llm_anchors.md §1.3 — repeat_kv, rotate_half RoPE with fp32
cos/sin, RMSNorm in fp32 then weight, softmax in fp32, q/k norm before RoPE (Qwen3), additive finfo.min causal
mask. transformers itself is not installable here (no PyPI), so this is an independent re-implementation in a
different formulation from the C++ code (which reshapes queries for GQA and rotates halves in place), not
transformers' own code. The safetensors files are written by this script's own writer, not by russ.
"""
import json
import os
import struct

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))


def write_safetensors(path, tensors):
    """tensors: dict name -> (np array, dtype string). Own minimal writer (sorted by name, 8-byte padded header)."""
    header, blobs, offset = {"__metadata__": {"format": "pt"}}, [], 0
    for name in sorted(tensors):
        arr, dtype = tensors[name]
        if dtype == "F32":
            data = np.ascontiguousarray(arr, dtype="<f4").tobytes()
        elif dtype == "BF16":
            data = (np.ascontiguousarray(arr, dtype="<f4").view("<u4") >> 16).astype("<u2").tobytes()
        else:
            raise ValueError(dtype)
        header[name] = {"dtype": dtype, "shape": list(arr.shape), "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    text = json.dumps(header).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for b in blobs:
            f.write(b)


def bf16_round(a):
    u = np.ascontiguousarray(a, dtype="<f4").view("<u4") >> 16
    return (u.astype("<u4") << 16).view("<f4")


def rms_norm(x, w, eps):
    xf = x.to(torch.float32)
    var = xf.pow(2).mean(-1, keepdim=True)
    return w * (xf * torch.rsqrt(var + eps)).to(x.dtype)


def rotate_half(x):
    x1, x2 = x[..., : x.shape[-1] // 2], x[..., x.shape[-1] // 2:]
    return torch.cat((-x2, x1), dim=-1)


def repeat_kv(h, n_rep):
    b, kv, s, d = h.shape
    if n_rep == 1:
        return h
    return h[:, :, None, :, :].expand(b, kv, n_rep, s, d).reshape(b, kv * n_rep, s, d)


def forward(cfg, W, ids):
    B, L = ids.shape
    H, KV = cfg["num_attention_heads"], cfg["num_key_value_heads"]
    D = cfg.get("head_dim") or cfg["hidden_size"] // H
    eps = cfg["rms_norm_eps"]
    qwen3 = cfg["model_type"] == "qwen3"
    x = W["model.embed_tokens.weight"][ids]
    theta = cfg["rope_theta"] if "rope_theta" in cfg else cfg["rope_parameters"]["rope_theta"]
    inv_freq = 1.0 / (theta ** (torch.arange(0, D, 2, dtype=torch.int64).float() / D))
    pos = torch.arange(L, dtype=torch.float32)
    freqs = (inv_freq[:, None] @ pos[None, :]).transpose(0, 1)
    emb = torch.cat((freqs, freqs), dim=-1)
    cos, sin = emb.cos()[None, None], emb.sin()[None, None]
    mask = torch.full((L, L), torch.finfo(torch.float32).min).triu(1)[None, None]

    def lin(h, name):
        y = h @ W[name + ".weight"].T
        if name + ".bias" in W:
            y = y + W[name + ".bias"]
        return y

    for i in range(cfg["num_hidden_layers"]):
        p = f"model.layers.{i}."
        h = rms_norm(x, W[p + "input_layernorm.weight"], eps)
        q = lin(h, p + "self_attn.q_proj").view(B, L, H, D)
        k = lin(h, p + "self_attn.k_proj").view(B, L, KV, D)
        v = lin(h, p + "self_attn.v_proj").view(B, L, KV, D)
        if qwen3:
            q = rms_norm(q, W[p + "self_attn.q_norm.weight"], eps)
            k = rms_norm(k, W[p + "self_attn.k_norm.weight"], eps)
        q, k, v = q.transpose(1, 2), k.transpose(1, 2), v.transpose(1, 2)
        q = q * cos + rotate_half(q) * sin
        k = k * cos + rotate_half(k) * sin
        k, v = repeat_kv(k, H // KV), repeat_kv(v, H // KV)
        a = torch.matmul(q, k.transpose(2, 3)) * D ** -0.5 + mask
        a = torch.softmax(a, dim=-1, dtype=torch.float32).to(q.dtype)
        o = torch.matmul(a, v).transpose(1, 2).reshape(B, L, H * D)
        x = x + lin(o, p + "self_attn.o_proj")
        h = rms_norm(x, W[p + "post_attention_layernorm.weight"], eps)
        g = torch.nn.functional.silu(lin(h, p + "mlp.gate_proj")) * lin(h, p + "mlp.up_proj")
        x = x + lin(g, p + "mlp.down_proj")
    x = rms_norm(x, W["model.norm.weight"], eps)
    head = W["model.embed_tokens.weight"] if cfg["tie_word_embeddings"] else W["lm_head.weight"]
    return x @ head.T


def make(name, cfg, bf16_names, shards, seed):
    rng = np.random.default_rng(seed)
    H, KV, hid, inter = cfg["num_attention_heads"], cfg["num_key_value_heads"], cfg["hidden_size"], cfg["intermediate_size"]
    D = cfg.get("head_dim") or hid // H
    shapes = {"model.embed_tokens.weight": (cfg["vocab_size"], hid), "model.norm.weight": (hid,)}
    if not cfg["tie_word_embeddings"]:
        shapes["lm_head.weight"] = (cfg["vocab_size"], hid)
    for i in range(cfg["num_hidden_layers"]):
        p = f"model.layers.{i}."
        shapes.update({p + "input_layernorm.weight": (hid,), p + "post_attention_layernorm.weight": (hid,),
                       p + "self_attn.q_proj.weight": (H * D, hid), p + "self_attn.k_proj.weight": (KV * D, hid),
                       p + "self_attn.v_proj.weight": (KV * D, hid), p + "self_attn.o_proj.weight": (hid, H * D),
                       p + "mlp.gate_proj.weight": (inter, hid), p + "mlp.up_proj.weight": (inter, hid),
                       p + "mlp.down_proj.weight": (hid, inter)})
        if cfg["model_type"] == "qwen3":
            shapes.update({p + "self_attn.q_norm.weight": (D,), p + "self_attn.k_norm.weight": (D,)})
        if cfg.get("attention_bias"):
            for m, n in (("q", H * D), ("k", KV * D), ("v", KV * D), ("o", hid)):
                shapes[p + f"self_attn.{m}_proj.bias"] = (n,)
    arrays = {}
    for n, s in sorted(shapes.items()):
        if n.endswith("norm.weight"):
            a = 1.0 + 0.1 * rng.standard_normal(s)
        else:
            a = 0.15 * rng.standard_normal(s)
        a = a.astype(np.float32)
        dtype = "BF16" if any(b in n for b in bf16_names) else "F32"
        if dtype == "BF16":
            a = bf16_round(a)
        arrays[n] = (a, dtype)
    out = os.path.join(HERE, name)
    os.makedirs(out, exist_ok=True)
    for f in os.listdir(out):
        os.remove(os.path.join(out, f))
    with open(os.path.join(out, "config.json"), "w") as f:
        json.dump(cfg, f, indent=2)
    names = sorted(arrays)
    if shards == 1:
        write_safetensors(os.path.join(out, "model.safetensors"), arrays)
    else:
        weight_map, total = {}, 0
        for k in range(shards):
            shard = f"model-{k + 1:05d}-of-{shards:05d}.safetensors"
            part = {n: arrays[n] for n in names[k::shards]}
            write_safetensors(os.path.join(out, shard), part)
            for n in part:
                weight_map[n] = shard
                total += part[n][0].size * (2 if part[n][1] == "BF16" else 4)
        with open(os.path.join(out, "model.safetensors.index.json"), "w") as f:
            json.dump({"metadata": {"total_size": total}, "weight_map": weight_map}, f, indent=2)
    W = {n: torch.from_numpy(a.copy()) for n, (a, _) in arrays.items()}
    ids = torch.from_numpy(np.random.default_rng(seed + 1).integers(0, cfg["vocab_size"], size=(2, 9)))
    with torch.no_grad():
        logits = forward(cfg, W, ids)
    with open(os.path.join(out, "expected_logits.json"), "w") as f:
        json.dump({"reference": "tests/data/model/make_parity_fixture.py (torch " + torch.__version__ + ")",
                   "ids": ids.tolist(), "logits": [[[round(float(v), 7) for v in pos] for pos in row] for row in logits]}, f)


if __name__ == "__main__":
    make("tiny_qwen3", {"architectures": ["Qwen3ForCausalLM"], "model_type": "qwen3", "vocab_size": 97,
                        "hidden_size": 32, "intermediate_size": 48, "num_hidden_layers": 2, "num_attention_heads": 4,
                        "num_key_value_heads": 2, "head_dim": 16, "hidden_act": "silu", "rms_norm_eps": 1e-6,
                        "rope_theta": 10000.0, "max_position_embeddings": 128, "tie_word_embeddings": True,
                        "attention_bias": False, "torch_dtype": "float32"},
         bf16_names=[], shards=1, seed=1)
    # transformers >= 5 spelling: rope_parameters and dtype; BF16-stored MLP weights; two shards with an index.
    make("tiny_llama", {"architectures": ["LlamaForCausalLM"], "model_type": "llama", "vocab_size": 101,
                        "hidden_size": 48, "intermediate_size": 64, "num_hidden_layers": 2, "num_attention_heads": 6,
                        "num_key_value_heads": 2, "hidden_act": "silu", "rms_norm_eps": 1e-5,
                        "rope_parameters": {"rope_type": "default", "rope_theta": 500000.0},
                        "max_position_embeddings": 128, "tie_word_embeddings": False,
                        "attention_bias": True, "dtype": "float32"},
         bf16_names=["mlp."], shards=2, seed=2)

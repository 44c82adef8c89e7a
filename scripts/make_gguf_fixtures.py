#!/usr/bin/env python3
"""GGUF fixtures for tests/model/gguf_test.cpp, made with PyPI's gguf package (the bit-exact dequantisation reference).

Writes tests/data/gguf/dequant.gguf: for every tensor type russ reads, a tensor "<type>" of random raw blocks (every
bit pattern of the quants; scales drawn as finite fp16 values) and "<type>.ref", the float32 values gguf-py's
`dequantize` gives for it. With --model, also tests/data/gguf/smollm2_dequant.json: per tensor of the real
SmolLM2 GGUF its type, shape and the SHA-256 of gguf-py's float32 dequantisation.

Usage: .venv-ref/bin/python scripts/make_gguf_fixtures.py [--model models/smollm2/SmolLM2-135M-Instruct.Q4_1.gguf]
"""
import argparse
import hashlib
import json
import os

import numpy as np
import gguf
from gguf import GGMLQuantizationType as T
from gguf.quants import dequantize, quantize

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "tests", "data", "gguf")

# Byte offsets of the fp16 scale fields inside one block (ggml-common.h layouts).
SCALE_FIELDS = {
    T.Q4_0: [0], T.Q4_1: [0, 2], T.Q5_0: [0], T.Q5_1: [0, 2], T.Q8_0: [0],
    T.Q4_K: [0, 2], T.Q5_K: [0, 2], T.Q6_K: [208],
}



def load_hf_gguf(path):
    """transformers' model from a GGUF, float32. A GGUF without output.weight ties the head to the embedding, but
    transformers 4.46's GGUF config conversion leaves tie_word_embeddings at LlamaConfig's default (False) and
    initialises lm_head at random (its "newly initialized: ['lm_head.weight']" warning): ask for the tie explicitly."""
    import gguf as _gguf
    import torch
    from transformers import AutoModelForCausalLM
    tied = not any(t.name == "output.weight" for t in _gguf.GGUFReader(path).tensors)
    m = AutoModelForCausalLM.from_pretrained(os.path.dirname(os.path.abspath(path)), gguf_file=os.path.basename(path),
                                             torch_dtype=torch.float32, tie_word_embeddings=tied)
    if tied:
        assert m.lm_head.weight.data_ptr() == m.model.embed_tokens.weight.data_ptr(), "lm_head is not tied"
    m.eval()
    return m

def random_blocks(rng, qtype, rows, cols):
    block_elems, block_bytes = gguf.GGML_QUANT_SIZES[qtype]
    n_blocks = rows * cols // block_elems
    raw = rng.integers(0, 256, size=(n_blocks, block_bytes), dtype=np.uint8)
    for off in SCALE_FIELDS[qtype]:
        scales = (rng.standard_normal(n_blocks) * 0.05).astype(np.float16)
        raw[:, off:off + 2] = scales.view(np.uint8).reshape(n_blocks, 2)
    return raw.reshape(rows, cols // block_elems * block_bytes)


def make_dequant(path):
    rng = np.random.default_rng(20261222)
    w = gguf.GGUFWriter(path, "russ-fixture")
    rows, cols = 3, 512
    f32 = rng.standard_normal((rows, cols)).astype(np.float32)
    w.add_tensor("F32", f32)
    w.add_tensor("F32.ref", f32)
    f16 = (rng.standard_normal((rows, cols)) * 3).astype(np.float16)
    f16.view(np.uint16)[0, :8] = [0x0001, 0x03FF, 0x0400, 0x7BFF, 0x8001, 0x3C00, 0x0000, 0x8000]  # subnormals, limits
    w.add_tensor("F16", f16)
    w.add_tensor("F16.ref", f16.astype(np.float32))
    bf16 = rng.integers(0, 1 << 16, size=(rows, cols), dtype=np.uint16)
    bf16[(bf16 & 0x7F80) == 0x7F80] &= 0xBFFF  # no inf/NaN exponents
    w.add_tensor("BF16", bf16.view(np.uint8).reshape(rows, cols * 2), raw_dtype=T.BF16)
    w.add_tensor("BF16.ref", dequantize(bf16.view(np.uint8).reshape(rows, cols * 2), T.BF16).astype(np.float32))
    for qtype in [T.Q4_0, T.Q4_1, T.Q5_0, T.Q5_1, T.Q8_0, T.Q4_K, T.Q5_K, T.Q6_K]:
        raw = random_blocks(rng, qtype, rows, cols)
        ref = dequantize(raw, qtype).astype(np.float32)
        assert ref.shape == (rows, cols), (qtype, ref.shape)
        w.add_tensor(qtype.name, raw, raw_dtype=qtype)
        w.add_tensor(qtype.name + ".ref", ref)
    # The writer's encodings: gguf-py's Q8_0 quantisation and numpy's float32 -> float16 rounding of the same input.
    src = (rng.standard_normal((rows, cols)) * np.exp(rng.uniform(-12, 4, size=(rows, 1)))).astype(np.float32)
    src[0, :4] = [0.0, 65520.0, -70000.0, 2.0 ** -25]  # overflow to inf, a subnormal tie
    w.add_tensor("encode.source", src)
    w.add_tensor("encode.q8_0", quantize(src, T.Q8_0), raw_dtype=T.Q8_0)
    w.add_tensor("encode.f16", src.astype(np.float16))
    w.write_header_to_file()
    w.write_kv_data_to_file()
    w.write_tensors_to_file()
    w.close()


def make_model_hashes(model, path):
    r = gguf.GGUFReader(model)
    out = {}
    for t in r.tensors:
        vals = dequantize(t.data, t.tensor_type).astype(np.float32)
        out[t.name] = {"type": t.tensor_type.name, "shape": [int(x) for x in reversed(t.shape)],
                       "sha256": hashlib.sha256(np.ascontiguousarray(vals).tobytes()).hexdigest()}
    with open(path, "w") as f:
        json.dump({"model": os.path.basename(model), "gguf": gguf.__version__ if hasattr(gguf, "__version__") else "",
                   "tensors": out}, f, indent=1, sort_keys=True)


def make_logits(model, path):
    """transformers' float32 logits of SmolLM2 on two prompts (token ids of russ's tokenizer, checked equal to
    tokenizers' in the tokenizer fixtures): per position the top-1 id, the maximum logit and the next token's logit,
    and the whole vocabulary's logits at each prompt's last position (binary float32 beside the JSON)."""
    import torch
    from transformers import AutoModelForCausalLM
    m = load_hf_gguf(model)
    m.eval()
    rng = np.random.default_rng(5)
    prompts = []
    full = []
    for k in range(2):
        ids = [int(x) for x in rng.integers(0, 49152, size=200)] if k == 1 else None
        if ids is None:  # a real-text prompt: ids of a guideline (tokenised by the HF tokenizer from the GGUF)
            from transformers import AutoTokenizer
            tok = AutoTokenizer.from_pretrained(os.path.dirname(os.path.abspath(model)), gguf_file=os.path.basename(model))
            text = open(os.path.join(HERE, "..", "guidelines/handbook/heldout", sorted(os.listdir(
                os.path.join(HERE, "..", "guidelines/handbook/heldout")))[0])).read()
            ids = tok(text, add_special_tokens=False)["input_ids"][:200]
        with torch.no_grad():
            lg = m(torch.tensor([ids])).logits[0].float().numpy()
        nxt = ids[1:] + [ids[0]]
        prompts.append({"ids": ids, "top1": lg.argmax(-1).tolist(), "max_logit": lg.max(-1).tolist(),
                        "next_logit": [float(lg[i, nxt[i]]) for i in range(len(ids))]})
        full.append(lg[-1].astype(np.float32))
    with open(path + ".json", "w") as f:
        json.dump({"model": os.path.basename(model), "prompts": prompts}, f)
    np.stack(full).astype("<f4").tofile(path + ".last.f32")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="")
    ap.add_argument("--logits", action="store_true", help="also the transformers logits fixture (needs --model)")
    a = ap.parse_args()
    os.makedirs(OUT, exist_ok=True)
    make_dequant(os.path.join(OUT, "dequant.gguf"))
    if a.model:
        make_model_hashes(a.model, os.path.join(OUT, "smollm2_dequant.json"))
    if a.model and a.logits:
        make_logits(a.model, os.path.join(OUT, "smollm2_logits"))
    print("wrote", OUT)


if __name__ == "__main__":
    main()

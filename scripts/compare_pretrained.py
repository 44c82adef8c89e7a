#!/usr/bin/env python3
"""russ's inference on a GGUF against two independent implementations of the same file (issue 19's measurements).

1. transformers (loads the GGUF, dequantises to float32, reverses llama.cpp's Q/K permutation): max |Δlogit| over
   every position and vocabulary entry of N prompts of >= 200 tokens.
2. llama.cpp (llama-cpp-python; multiplies the Q4_1 weights with 8-bit-quantised activations): the share of
   teacher-forced positions whose top-1 next token agrees, and the mean |Δ log p(next token)|.
3. With --export, the same llama.cpp comparison for a GGUF that russ wrote (`russ model export-gguf`).

The prompts are the handbook's guideline files (held-out first), tokenised by russ itself (`russ tokenizer encode`),
cut to --tokens tokens. Prints one JSON object; --out writes it too.

Usage: .venv-ref/bin/python scripts/compare_pretrained.py [--gguf models/smollm2/SmolLM2-135M-Instruct.Q4_1.gguf]
       [--russ build/russ] [--prompts 5] [--llama-prompts 10] [--tokens 256] [--export /tmp/smol_f16.gguf] [--out F]
"""
import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from make_gguf_fixtures import load_hf_gguf  # noqa: E402  (the tie transformers 4.46 forgets)



def prompts(russ, gguf, n, tokens):
    files = sorted(glob.glob(os.path.join(ROOT, "guidelines/handbook/heldout/*.yaml"))) + \
        sorted(glob.glob(os.path.join(ROOT, "guidelines/handbook/train/*.yaml")))
    out = []
    for f in files[:n]:
        ids = json.loads(subprocess.check_output([russ, "tokenizer", "encode", "--model", gguf, "--file", f, "--json"]))
        if len(ids) < 200:
            sys.exit(f"{f}: only {len(ids)} tokens")
        out.append((os.path.basename(f), ids[:tokens]))
    return out


def russ_logits(russ, model, ids):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "l.npy")
        subprocess.check_call([russ, "model", "logits", "--model", model, "--ids", ",".join(map(str, ids)), "--out", path])
        return np.load(path)


def log_softmax(x):
    x = x.astype(np.float64)
    m = x.max(axis=-1, keepdims=True)
    return x - m - np.log(np.exp(x - m).sum(axis=-1, keepdims=True))


def compare_llama(russ_rows, model_path, ps):
    from llama_cpp import Llama
    llm = Llama(model_path=model_path, n_ctx=2048, logits_all=True, n_threads=2, verbose=False, n_batch=512)
    agree = total = 0
    dlp = []
    for (name, ids), ours in zip(ps, russ_rows):
        llm.reset()
        llm.eval(ids)
        theirs = np.array(llm.scores[: len(ids)], dtype=np.float32)
        a, b = log_softmax(ours), log_softmax(theirs)
        nxt = np.array(ids[1:])
        agree += int((ours[:-1].argmax(-1) == theirs[:-1].argmax(-1)).sum())
        total += len(ids) - 1
        dlp.extend(np.abs(a[np.arange(len(nxt)), nxt] - b[np.arange(len(nxt)), nxt]).tolist())
    return {"positions": total, "top1_agreement": agree / total, "mean_abs_dlogprob": float(np.mean(dlp)),
            "max_abs_dlogprob": float(np.max(dlp))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--gguf", default=os.path.join(ROOT, "models/smollm2/SmolLM2-135M-Instruct.Q4_1.gguf"))
    ap.add_argument("--russ", default=os.path.join(ROOT, "build/russ"))
    ap.add_argument("--prompts", type=int, default=5)
    ap.add_argument("--llama-prompts", type=int, default=10)
    ap.add_argument("--tokens", type=int, default=256)
    ap.add_argument("--export", default="", help="write a russ F16 export here and compare it with llama.cpp too")
    ap.add_argument("--skip-transformers", action="store_true")
    ap.add_argument("--skip-llama", action="store_true")
    ap.add_argument("--out", default="")
    a = ap.parse_args()
    result = {"gguf": os.path.basename(a.gguf), "tokens_per_prompt": a.tokens}
    ps = prompts(a.russ, a.gguf, max(a.prompts, a.llama_prompts), a.tokens)
    t = time.time()
    ours = [russ_logits(a.russ, a.gguf, ids) for _, ids in ps]
    result["russ_seconds"] = round(time.time() - t, 1)

    if not a.skip_transformers:
        import torch
        import transformers
        from transformers import AutoModelForCausalLM
        t = time.time()
        m = load_hf_gguf(a.gguf)
        m.eval()
        worst = []
        for (name, ids), mine in zip(ps[: a.prompts], ours):
            with torch.no_grad():
                ref = m(torch.tensor([ids])).logits[0].float().numpy()
            worst.append({"prompt": name, "tokens": len(ids), "max_abs_dlogit": float(np.abs(ref - mine).max()),
                          "top1_agreement": float((ref.argmax(-1) == mine.argmax(-1)).mean())})
        result["transformers"] = {"version": transformers.__version__, "torch": torch.__version__,
                                  "max_abs_dlogit": max(w["max_abs_dlogit"] for w in worst), "prompts": worst,
                                  "seconds": round(time.time() - t, 1)}
        del m

    if not a.skip_llama:
        import llama_cpp
        result["llama_cpp"] = compare_llama(ours[: a.llama_prompts], a.gguf, ps[: a.llama_prompts])
        result["llama_cpp"]["version"] = llama_cpp.__version__
    if a.export and not a.skip_llama:
        subprocess.check_call([a.russ, "model", "export-gguf", "--model", a.gguf, "--out", a.export, "--type", "f16"])
        exp = [russ_logits(a.russ, a.export, ids) for _, ids in ps[: a.llama_prompts]]
        result["russ_export_vs_russ_max_abs_dlogit"] = float(max(np.abs(x - y).max() for x, y in zip(exp, ours)))
        result["llama_cpp_on_russ_export"] = compare_llama(exp, a.export, ps[: a.llama_prompts])
    print(json.dumps(result, indent=1))
    if a.out:
        with open(a.out, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()

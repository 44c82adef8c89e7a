#!/usr/bin/env python3
# Writes the small hand-made seeds of the model-format fuzz corpora (fuzz/corpus/{safetensors,gguf}/); the larger
# seeds are copies of test fixtures. Run from the repository root: python3 fuzz/corpus/make_model_seeds.py
import json, struct

def safetensors(tensors, metadata=None):
    header, data = {}, b""
    if metadata:
        header["__metadata__"] = metadata
    for name, dtype, shape, raw in tensors:
        header[name] = {"dtype": dtype, "shape": shape, "data_offsets": [len(data), len(data) + len(raw)]}
        data += raw
    h = json.dumps(header).encode()
    h += b" " * (-len(h) % 8)
    return struct.pack("<Q", len(h)) + h + data

def gguf_string(s):
    b = s.encode()
    return struct.pack("<Q", len(b)) + b

def gguf_kv(key, kind, value):
    out = gguf_string(key)
    if kind == "str":
        return out + struct.pack("<I", 8) + gguf_string(value)
    if kind == "u32":
        return out + struct.pack("<II", 4, value)
    if kind == "f32":
        return out + struct.pack("<If", 6, value)
    if kind == "bool":
        return out + struct.pack("<IB", 7, value)
    if kind == "strs":
        return out + struct.pack("<IIQ", 9, 8, len(value)) + b"".join(gguf_string(v) for v in value)
    if kind == "i32s":
        return out + struct.pack("<IIQ", 9, 5, len(value)) + b"".join(struct.pack("<i", v) for v in value)
    raise ValueError(kind)

def byte_level_alphabet():
    bs = list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) + list(range(ord("®"), ord("ÿ") + 1))
    cs, n = bs[:], 0
    for b in range(256):
        if b not in bs:
            bs.append(b); cs.append(256 + n); n += 1
    return [chr(c) for _, c in sorted(zip(bs, cs))]

def gguf_with_tokenizer():
    tokens = byte_level_alphabet() + ["Ġt", "he", "Ġthe", "ki", "Ġki", "<|im_start|>", "<|im_end|>"]
    types = [1] * (len(tokens) - 2) + [3, 3]
    merges = ["Ġ t", "h e", "Ġt he", "k i", "Ġ ki"]
    kvs = [gguf_kv("general.architecture", "str", "llama"), gguf_kv("general.alignment", "u32", 32),
           gguf_kv("tokenizer.ggml.model", "str", "gpt2"), gguf_kv("tokenizer.ggml.pre", "str", "smollm"),
           gguf_kv("tokenizer.ggml.tokens", "strs", tokens), gguf_kv("tokenizer.ggml.token_type", "i32s", types),
           gguf_kv("tokenizer.ggml.merges", "strs", merges), gguf_kv("tokenizer.ggml.bos_token_id", "u32", len(tokens) - 2),
           gguf_kv("tokenizer.ggml.eos_token_id", "u32", len(tokens) - 1), gguf_kv("tokenizer.ggml.add_bos_token", "bool", 0),
           gguf_kv("llama.rope.freq_base", "f32", 10000.0)]
    info = gguf_string("token_embd.weight") + struct.pack("<IQQIQ", 2, 4, 2, 0, 0)  # F32, dims [4, 2], offset 0
    out = b"GGUF" + struct.pack("<IQQ", 3, 1, len(kvs)) + b"".join(kvs) + info
    out += b"\0" * (-len(out) % 32)
    return out + struct.pack("<8f", *[0.5 * i for i in range(8)])

open("fuzz/corpus/safetensors/small.safetensors", "wb").write(safetensors(
    [("a", "F32", [2, 2], struct.pack("<4f", 1, 2, 3, 4)), ("b", "BF16", [3], b"\x80\x3f" * 3), ("c", "I64", [], struct.pack("<q", 7))],
    {"format": "pt"}))
open("fuzz/corpus/gguf/tokenizer.gguf", "wb").write(gguf_with_tokenizer())

#!/usr/bin/env python3
"""Writes tests/data/tokenizer/: the byte-level BPE parity fixtures of tests/model/bpe_tokenizer_test.cpp.

    .venv-ref/bin/python scripts/make_tokenizer_fixtures.py [--traces DIR/train.jsonl]   # scripts/reference_env.sh

  qwen3/tokenizer.json, tokenizer_config.json   Qwen3's files from ../shared/fixtures/qwen3-tokenizer, the JSON
                                                re-serialised compactly (same content, 5 MB instead of 11 MB)
  smollm2/tokenizer.json, tokenizer_config.json SmolLM2-135M-Instruct's tokenizer rebuilt with `tokenizers` from
                                                the GGUF's vocabulary, merges and control tokens, with SmolLM2's own
                                                pre-tokenizer (Digits one by one, then ByteLevel's GPT-2 split: what
                                                llama.cpp's `smollm` pre-type does). transformers' GGUF converter is not
                                                used: it drops the digit split and makes <|im_start|> the eos.
  parity.jsonl                                  one line per text: {"text", "qwen3": ids, "smollm2": ids, and
                                                "qwen3_decoded" where decoding does not give the text back (NFC)},
                                                ids from `tokenizers` with add_special_tokens=False
  features/NAME.json, features.jsonl            small tokenizers (a BPE trained here on the handbook) that exercise
                                                what the two real ones do not: lstrip/rstrip/single_word and
                                                normalized added tokens, every Split behavior and invert, Digits
                                                runs, ByteLevel's prefix space and own regex, ignore_merges, a
                                                TemplateProcessing bos/eos ("NAME+special": add_special_tokens=True)

Texts: the whole handbook (every guideline file and tools.json, whole and line by line), paragraphs of the project's
docs, chat-rendered trace steps (from a `russ dataset build` JSONL when --traces is given) and adversarial text
(scripts, emoji with ZWJ, combining marks needing NFC, whitespace runs, digits, NUL, contractions, special tokens
inside text), plus seeded random mixes of all of them. The C++ build never runs Python; only this generator does.
"""
import argparse
import glob
import json
import os
import random
import shutil

from gguf import GGUFReader
from tokenizers import AddedToken, Regex, Tokenizer, decoders, models, normalizers, pre_tokenizers, processors, trainers

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "tests", "data", "tokenizer")
QWEN3_SRC = os.path.join(ROOT, "..", "shared", "fixtures", "qwen3-tokenizer")
SMOLLM2_GGUF = os.path.join(ROOT, "models", "smollm2", "SmolLM2-135M-Instruct.Q4_1.gguf")


def compact(obj):
    return json.dumps(obj, ensure_ascii=False, separators=(",", ":"))


def write_qwen3():
    os.makedirs(os.path.join(OUT, "qwen3"), exist_ok=True)
    with open(os.path.join(QWEN3_SRC, "tokenizer.json"), encoding="utf-8") as f:
        doc = json.load(f)
    with open(os.path.join(OUT, "qwen3", "tokenizer.json"), "w", encoding="utf-8") as f:
        f.write(compact(doc))
    shutil.copyfile(os.path.join(QWEN3_SRC, "tokenizer_config.json"), os.path.join(OUT, "qwen3", "tokenizer_config.json"))


def gguf_field(reader, key):
    field = reader.fields[key]
    if field.types[0].name == "ARRAY":
        items = [field.parts[i] for i in field.data]
        if field.types[1].name == "STRING":
            return [bytes(p).decode("utf-8") for p in items]
        return [int(p[0]) for p in items]
    part = field.parts[field.data[0]]
    return bytes(part).decode("utf-8") if field.types[0].name == "STRING" else part[0].item()


def write_smollm2():
    reader = GGUFReader(SMOLLM2_GGUF)
    assert gguf_field(reader, "tokenizer.ggml.model") == "gpt2" and gguf_field(reader, "tokenizer.ggml.pre") == "smollm"
    tokens = gguf_field(reader, "tokenizer.ggml.tokens")
    types = gguf_field(reader, "tokenizer.ggml.token_type")
    merges = [tuple(m.split(" ")) for m in gguf_field(reader, "tokenizer.ggml.merges")]
    tok = Tokenizer(models.BPE(vocab={t: i for i, t in enumerate(tokens)}, merges=merges, ignore_merges=False))
    tok.pre_tokenizer = pre_tokenizers.Sequence(
        [pre_tokenizers.Digits(individual_digits=True), pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=True)])
    tok.decoder = decoders.ByteLevel()
    control = [AddedToken(t, special=True, normalized=False) for t, ty in zip(tokens, types) if ty == 3]
    tok.add_special_tokens(control)
    doc = json.loads(tok.to_str())
    doc["model"]["merges"] = [" ".join(m) for m in doc["model"]["merges"]]  # the older "a b" form: both are read
    os.makedirs(os.path.join(OUT, "smollm2"), exist_ok=True)
    with open(os.path.join(OUT, "smollm2", "tokenizer.json"), "w", encoding="utf-8") as f:
        f.write(compact(doc))
    name = {i: t for i, t in enumerate(tokens)}
    config = {"add_bos_token": False, "add_eos_token": False,
              "bos_token": name[gguf_field(reader, "tokenizer.ggml.bos_token_id")],
              "eos_token": name[gguf_field(reader, "tokenizer.ggml.eos_token_id")],
              "pad_token": name[gguf_field(reader, "tokenizer.ggml.padding_token_id")],
              "unk_token": name[gguf_field(reader, "tokenizer.ggml.unknown_token_id")],
              "clean_up_tokenization_spaces": False, "tokenizer_class": "GPT2Tokenizer"}
    with open(os.path.join(OUT, "smollm2", "tokenizer_config.json"), "w", encoding="utf-8") as f:
        json.dump(config, f, indent=2, ensure_ascii=False)
        f.write("\n")


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


def handbook_texts():
    texts = []
    files = sorted(glob.glob(os.path.join(ROOT, "guidelines", "handbook", "**", "*.yaml"), recursive=True))
    files += [os.path.join(ROOT, "guidelines", "handbook", "tools.json"), os.path.join(ROOT, "guidelines", "handbook", "README.md")]
    for path in files:
        text = read(path)
        texts.append(text)
        texts += [line for line in text.split("\n") if line.strip()]
    return texts


def doc_texts(limit):
    paragraphs = []
    for path in [os.path.join(ROOT, "README.md")] + sorted(glob.glob(os.path.join(ROOT, "docs", "*.md"))):
        paragraphs += [p for p in read(path).split("\n\n") if p.strip()]
    return paragraphs[:limit]


def chatml(messages):
    out = ""
    for m in messages:
        content = m.get("content") or ""
        if m.get("tool_calls"):
            for call in m["tool_calls"]:
                fn = call.get("function", call)
                content += "<tool>" + json.dumps({"name": fn.get("name"), "arguments": fn.get("arguments")}) + "</tool>"
        out += "<|im_start|>" + m["role"] + "\n" + content + "<|im_end|>\n"
    return out


def trace_texts(path, limit):
    """Each step's last turns (observation + tool call) rendered as ChatML; every 16th step's whole conversation
    (system prompt with the catalog included: long, so only a sample keeps the fixture small)."""
    if not path:
        return []
    texts = []
    with open(path, encoding="utf-8") as f:
        for i, line in enumerate(f):
            messages = json.loads(line).get("messages", [])
            if i % 16 == 0:
                texts.append(chatml(messages))
            texts.append(chatml(messages[-2:]))
            texts.append(messages[-1].get("content") or "" if messages else "")
            if len(texts) >= limit:
                break
    return texts


ADVERSARIAL = [
    "", " ", "  ", "\t", "\n", "\r\n", "\n\n\n", " \n ", "a\r\nb\r\n", "\t\tindented\ttabs\t", "x  \t \n  y",
    "trailing spaces   ", "   leading", "a" + " " * 37 + "b", "\u00a0non-breaking\u00a0space", "\u3000ideographic\u3000space",
    "\u2028line sep\u2029para sep", "\u0085next line", "\u180emongolian vowel separator", "\u200bzero\u200bwidth",
    "1234567890", "3.14159265358979", "12,345,678.90", "phone +49 (89) 1234-5678", "٠١٢٣٤٥٦٧٨٩ Arabic-Indic digits",
    "१२३ Devanagari digits", "½ ¾ ⅓ Ⅻ ① superscript ² ³", "x" + "9" * 120, "0" * 500,
    "I'm sure you're right, they've said we'll go, it's John's and I'd've", "DON'T SHOUT, IT'S FINE, WE'LL SEE",
    "'s 't 're 've 'm 'll 'd", "'S 'T 'RE 'VE 'M 'LL 'D", "rock'n'roll o'clock", "long s: 'ſ and kelvin 'K",
    "日本語のテキストと漢字、ひらがな、カタカナ。", "中文文本：肝脏右叶超声检查。", "한국어 텍스트와 초음파 검사",
    "العربية: فحص الكبد بالموجات فوق الصوتية", "עברית: בדיקת אולטרסאונד", "हिन्दी: यकृत का अल्ट्रासाउंड परीक्षण",
    "Русский: ультразвуковое исследование печени", "Ελληνικά: υπερηχογράφημα", "ภาษาไทย: การตรวจอัลตราซาวด์",
    "Tiếng Việt: siêu âm gan", "Türkçe: karaciğer ultrasonu İıĞğ", "Deutsch: Größe, Straße, Übelkeit", "ǅǈǋ titlecase",
    "emoji 😀😃😄 👍🏽 🇩🇪🇯🇵", "family 👨‍👩‍👧‍👦 and 👩🏽‍⚕️ doctor", "keycap 1️⃣ #️⃣ and ❤️‍🔥", "🏳️‍🌈 flag",
    "e\u0301 vs \u00e9", "A\u030a vs \u00c5 vs \u212b", "a\u0323\u0307 vs a\u0307\u0323", "\u1100\u1161\u11a8 jamo",
    "o\u0308\u0301 stacked", "\u0065\u0301\u0302\u0303\u0304 many marks", "ﬁ ligature ﬀ ﬃ", "Ω ohm vs Ω omega",
    "q\u0307\u0323 dots", "\u0915\u094d\u0937 conjunct", "\u0301 leading combining mark", "x\u20dd enclosing",
    "NUL\u0000inside", "\u0000", "\u0001\u0002\u0003 control", "\u007f delete", "bell\u0007", "\ufeffBOM", "\ufffd replacement",
    "<|im_start|>", "<|im_end|>", "<|endoftext|>", "<think>", "</think>", "<tool_call>", "</tool_call>",
    "<|im_start|>user\nScan the left kidney<|im_end|>\n<|im_start|>assistant\n",
    "<think>plan the sweep</think><tool>{\"name\": \"plan_trajectory\", \"arguments\": {\"organ\": \"kidney\"}}</tool>",
    "x<think>y</think>z", " <think> spaced </think> ", "<think><think></think></think>", "<<|im_end|>>",
    "<|im_start", "<|im_start|", "im_start|>", "<|im_end|><|im_end|><|im_end|>", "<|endoftext|>text<|endoftext|>",
    "<tool_response>{\"ok\": true}</tool_response>", "<|fim_prefix|>def f():<|fim_suffix|>  return 1<|fim_middle|>",
    "<repo_name>russ<file_sep>model/bpe.cpp<filename>x.py", "<jupyter_code>print(1)<jupyter_output>1",
    "{\"name\": \"finish\", \"arguments\": {\"status\": \"done\"}}", "def f(x):\n    return x ** 2\n\n\nprint(f(3))\n",
    "int main() {\n\tstd::vector<int> v{1, 2, 3};\n\treturn v[0];\n}\n", "SELECT * FROM t WHERE a = 'b';",
    "https://example.org/path?q=1&r=%20#frag", "user@example.com", "C:\\Windows\\System32", "~/.config/russ/*.json",
    "$$\\int_0^1 x^2\\,dx = \\frac{1}{3}$$", "≤ ≥ ≠ ± × ÷ ∑ ∏ √ ∞ → ← ↔ ⇒", "°C µm Å ‰ ¶ § © ® ™",
    "!!!???...,,,;;;:::---___===+++", "((( [[[ {{{ }}} ]]] )))", "\"quoted\" 'single' `back` «guillemets» „low“",
    "—em dash–en dash‐hyphen", "…ellipsis", "¡Hola! ¿Qué tal?", "a\u200db zwj between letters", "\U0001d400\U0001d401 math bold",
    "\U00020000\U0002a6d6 CJK ext B", "\ue000 private use", "19 mm/s at 13 N for 2.5 s", "T12-L5 level, 3rd–4th rib",
]


def random_texts(pool, count, seed):
    rng = random.Random(seed)
    pieces = [p for p in pool if p] + [" ", "  ", "\n", "\t", "\r\n", "'s", "'ll", "12", "345", "٣", "😀", "👨‍👩‍👧",
                                       "e\u0301", "<|im_end|>", "<think>", "</think>", "\u0000"]
    out = []
    for _ in range(count):
        parts = []
        for _ in range(rng.randint(1, 8)):
            p = rng.choice(pieces)
            if len(p) > 40:
                start = rng.randrange(len(p))
                p = p[start:start + rng.randint(1, 40)]
            parts.append(p)
        out.append("".join(parts))
    return out


LLAMA3_PATTERN = (r"(?i:'s|'t|'re|'ve|'m|'ll|'d)|[^\r\n\p{L}\p{N}]?\p{L}+|\p{N}{1,3}| ?[^\s\p{L}\p{N}]+[\r\n]*"
                  r"|\s*[\r\n]+|\s+(?!\S)|\s+")


def feature_tokenizers(corpus):
    """name -> Tokenizer: one trained byte-level vocabulary under differently configured pipelines."""
    base = Tokenizer(models.BPE())
    base.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    trainer = trainers.BpeTrainer(vocab_size=1200, min_frequency=2, show_progress=False,
                                  initial_alphabet=pre_tokenizers.ByteLevel.alphabet())
    base.train_from_iterator(corpus, trainer=trainer)
    model = json.loads(base.to_str())["model"]
    merges = [tuple(m) if isinstance(m, list) else tuple(m.split(" ")) for m in model["merges"]]

    def make(ignore_merges=False):
        t = Tokenizer(models.BPE(vocab=model["vocab"], merges=merges, ignore_merges=ignore_merges))
        t.decoder = decoders.ByteLevel()
        return t

    out = {}
    t = make()  # GPT-2 style: ByteLevel's own regex and prefix space; stripping and single-word added tokens
    t.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=True, use_regex=True)
    t.add_special_tokens([AddedToken("<mask>", lstrip=True, rstrip=True, single_word=True, normalized=False),
                          AddedToken("[SEP]", special=True, normalized=False)])
    t.add_tokens([AddedToken("scan", single_word=True, normalized=False), AddedToken(" probe", lstrip=True)])
    out["gpt2"] = t

    t = make(ignore_merges=True)  # Llama 3 style, with a bos added by the post-processor
    t.pre_tokenizer = pre_tokenizers.Sequence([pre_tokenizers.Split(Regex(LLAMA3_PATTERN), "isolated"),
                                               pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)])
    t.add_special_tokens([AddedToken("<|begin_of_text|>", special=True, normalized=False),
                          AddedToken("<|end_of_text|>", special=True, normalized=False)])
    t.post_processor = processors.TemplateProcessing(
        single="<|begin_of_text|> $A <|end_of_text|>", pair="<|begin_of_text|> $A <|begin_of_text|> $B",
        special_tokens=[("<|begin_of_text|>", t.token_to_id("<|begin_of_text|>")),
                        ("<|end_of_text|>", t.token_to_id("<|end_of_text|>"))])
    out["llama3"] = t

    t = make()  # every Split behavior, invert, Digits runs, NFC with a normalized added token
    t.normalizer = normalizers.Sequence([normalizers.NFC()])
    t.pre_tokenizer = pre_tokenizers.Sequence([
        pre_tokenizers.Split(Regex(r"[,;]"), "removed"),
        pre_tokenizers.Split(Regex(r"\s+"), "merged_with_previous"),
        pre_tokenizers.Split("-", "merged_with_next"),
        pre_tokenizers.Split(Regex(r"\p{Lu}"), "contiguous"),
        pre_tokenizers.Split(Regex(r"[^.]+"), "isolated", invert=True),
        pre_tokenizers.Digits(individual_digits=False),
        pre_tokenizers.ByteLevel(add_prefix_space=True, use_regex=False)])
    t.add_tokens([AddedToken("caf\u00e9", normalized=True), AddedToken("<obs>", normalized=False)])
    out["behaviors"] = t
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--traces", help="JSONL records of `russ dataset build` (train.jsonl, val.jsonl concatenated)")
    ap.add_argument("--trace-count", type=int, default=700)
    args = ap.parse_args()

    write_qwen3()
    write_smollm2()
    qwen3 = Tokenizer.from_file(os.path.join(OUT, "qwen3", "tokenizer.json"))
    smollm2 = Tokenizer.from_file(os.path.join(OUT, "smollm2", "tokenizer.json"))

    texts = handbook_texts() + doc_texts(300) + trace_texts(args.traces, args.trace_count) + ADVERSARIAL
    texts += random_texts(texts, 600, seed=19)
    unique = list(dict.fromkeys(texts))
    with open(os.path.join(OUT, "parity.jsonl"), "w", encoding="utf-8") as f:
        for t in unique:
            rec = {"text": t,
                   "qwen3": qwen3.encode(t, add_special_tokens=False).ids,
                   "smollm2": smollm2.encode(t, add_special_tokens=False).ids}
            decoded = qwen3.decode(rec["qwen3"], skip_special_tokens=False)
            if decoded != t:
                rec["qwen3_decoded"] = decoded
            f.write(compact(rec) + "\n")
    print(f"wrote {OUT}: {len(unique)} texts")

    corpus = handbook_texts() + doc_texts(300)
    features = feature_tokenizers(corpus)
    os.makedirs(os.path.join(OUT, "features"), exist_ok=True)
    for name, tok in features.items():
        with open(os.path.join(OUT, "features", name + ".json"), "w", encoding="utf-8") as f:
            f.write(compact(json.loads(tok.to_str())))
    extra = ["scan the probe", "rescan scan scanning scan.", "a <mask> b", "a<mask>b", "x  <mask>  y", "<mask>,<mask>",
             "[SEP] [SEP][SEP]", " probe probe  probe", "café cafe\u0301 CAFÉ", "<obs>1,2;3</obs>", "A-B-C--D",
             "ABC def GHI", "1.5.3...end.", "x\t\ty", "Mixed-Case, Words; 123-456 789."]
    feature_texts = list(dict.fromkeys(ADVERSARIAL + extra + random_texts(ADVERSARIAL + extra + corpus[:200], 400, seed=7)))
    with open(os.path.join(OUT, "features.jsonl"), "w", encoding="utf-8") as f:
        for t in feature_texts:
            rec = {"text": t}
            for name, tok in features.items():
                rec[name] = tok.encode(t, add_special_tokens=False).ids
            rec["llama3+special"] = features["llama3"].encode(t, add_special_tokens=True).ids
            f.write(compact(rec) + "\n")
    print(f"wrote {OUT}/features.jsonl: {len(feature_texts)} texts")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Chat-template fixtures for tests/datasets/model_chat_format_test.cpp, rendered by Hugging Face transformers.

Writes tests/data/chat/smollm2.json and tests/data/chat/qwen3.json: conversations (messages, tools, flags) and
the exact text `tokenizer.apply_chat_template(messages, tools=..., tokenize=False, add_generation_prompt=...)`
gives with that model's own Jinja template. The templates come from the model files, not from this script:
SmolLM2's from the GGUF metadata key `tokenizer.chat_template`, Qwen3's from its tokenizer_config.json.
Only the Jinja rendering matters, so both are rendered through the Qwen3 tokenizer object with
`chat_template=` set. Objects (tool schemas, tool-call arguments) are key-sorted before rendering, because the
C++ side holds them in nlohmann::json, which keeps keys sorted.

With --check FILE it writes nothing and instead renders a JSON list of {name, template: smollm2|qwen3,
messages, tools, add_generation_prompt, enable_thinking, expected} (e.g. ChatTemplate::model_messages dumped
with TemplateMessage::to_json and the render_prompt / render_target text) and reports every mismatch.

Usage: .venv-ref/bin/python scripts/make_chat_fixtures.py
       [--gguf models/smollm2/SmolLM2-135M-Instruct.Q4_1.gguf] [--qwen3 ../shared/fixtures/qwen3-tokenizer]
       [--check FILE]
"""
import argparse
import hashlib
import json
import os

import gguf
import transformers
from transformers import PreTrainedTokenizerFast

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, ".."))
OUT = os.path.join(ROOT, "tests", "data", "chat")


def sorted_keys(x):
    return json.loads(json.dumps(x, sort_keys=True))


def catalog_tools():
    """ToolCatalog::openai_tools(): each tool's type and function {name, description, parameters}."""
    with open(os.path.join(ROOT, "guidelines", "handbook", "tools.json"), encoding="utf-8") as f:
        tools = json.load(f)["tools"]
    return sorted_keys([{"type": t["type"], "function": {k: t["function"][k] for k in ("name", "description", "parameters")}}
                        for t in tools])


# ---- the pieces conversations are made of ----------------------------------------------------------------------

SYSTEM = ("You are a robot agent. Follow the guideline step by step, one tool call per turn. Reply with "
          "<think>reasoning</think> then <tool>{\"name\": ..., \"arguments\": {...}}</tool>.")
TASK = ("Task: scan the right kidney\n\nGuideline: Right kidney (longitudinal)\n1. Capture an RGB-D overview.\n"
        "2. Plan a trajectory from the costal margin to the iliac crest.\n3. Sweep at 15 mm/s with 8 N.")


def call(name, **arguments):
    return {"name": name, "arguments": arguments}


def protocol(think, c):
    """The paper's response text, as reward/protocol.h render_response writes it."""
    args = json.dumps(c["arguments"], sort_keys=True, ensure_ascii=False)
    return "<think>" + think + "</think><tool>{\"name\": " + json.dumps(c["name"]) + ", \"arguments\": " + args + "}</tool>"


CALLS = [
    ("The guideline starts with an RGB-D overview, so move to the overview pose.",
     call("execute_robot", target="pose", pose="rgbd_overview", purpose="capture", speed_mm_s=20)),
    ("The overview is captured; plan the sweep between the costal margin and the iliac crest.",
     call("plan_trajectory", organ="kidney", side="right", start="costal_margin", end="iliac_crest", probe_orientation="longitudinal")),
    ("Execute the planned sweep at 15 mm/s with 8 N as step 3 says.",
     call("execute_robot", target="trajectory", purpose="sweep", speed_mm_s=15, force_n=8.0)),
    ("The kidney is fully imaged; the examination is complete.",
     call("finish", status="success", summary="Right kidney imaged along its long axis.")),
]
OBSERVATIONS = [
    "Robot reached rgbd_overview; RGB-D capture stored.",
    "Trajectory planned: 14 waypoints, 212 mm.",
    "Sweep done; mean confidence 0.81, target visible in 64% of frames.",
    "Examination finished.",
]


def text_episode(steps, final_assistant=False, thinking=True):
    """system, user, then `steps` (assistant protocol text, tool observation) pairs; optionally a last assistant.

    With thinking off an assistant turn has no reasoning: its content is the tool block and its
    reasoning_content is "\\n", which the Qwen3 template renders as the same empty think block its generation
    prompt holds (ChatTemplate does this so that every step's prompt extends the previous one)."""
    msgs = [{"role": "system", "content": SYSTEM}, {"role": "user", "content": TASK}]
    n = steps + (1 if final_assistant else 0)
    for i in range(n):
        think, c = CALLS[i]
        if thinking:
            msgs.append({"role": "assistant", "content": protocol(think, c)})
        else:
            full = protocol(think, c)
            msgs.append({"role": "assistant", "content": full[full.index("<tool>"):], "reasoning_content": "\n"})
        if i < steps:
            msgs.append({"role": "tool", "content": OBSERVATIONS[i]})
    return msgs


def tool_call_episode(steps, final_assistant=False, thinking=True, system=SYSTEM):
    """Qwen3's own convention: reasoning_content + tool_calls, results as tool messages."""
    msgs = ([{"role": "system", "content": system}] if system is not None else []) + [{"role": "user", "content": TASK}]
    n = steps + (1 if final_assistant else 0)
    for i in range(n):
        think, c = CALLS[i]
        msgs.append({"role": "assistant", "content": "", "reasoning_content": think if thinking else "\n",
                     "tool_calls": [{"id": "call_%d" % i, "type": "function", "function": c}]})
        if i < steps:
            msgs.append({"role": "tool", "tool_call_id": "call_%d" % i, "content": OBSERVATIONS[i]})
    return msgs


UNICODE = "Überprüfe die Niere — 右肾 ✓ 🩺, 37 °C, 5 µm; “quotes” and \\ backslash\tand tab"
TOOLS_SMALL = [{"type": "function", "function": {
    "name": "voice_guidance", "description": "Speak to the patient — sagen Sie „Luft anhalten“.",
    "parameters": {"type": "object", "properties": {
        "instruction": {"type": "string", "enum": ["breath_hold", "breathe_normally"]},
        "duration_s": {"type": "number", "minimum": 0.5, "maximum": 30.0}},
        "required": ["instruction"]}}}]


def smollm2_conversations():
    c = []

    def add(name, messages, gen):
        c.append({"name": name, "messages": messages, "add_generation_prompt": gen})

    add("system_and_user_with_generation_prompt", text_episode(0), True)
    add("system_and_user_without_generation_prompt", text_episode(0), False)
    add("no_system_inserts_the_default_system_prompt", [{"role": "user", "content": "Hello"}], True)
    add("no_system_user_and_assistant", [{"role": "user", "content": "Hi"}, {"role": "assistant", "content": "Hello!"}], False)
    add("one_step_episode_tool_turn", text_episode(1), True)
    add("three_step_episode", text_episode(3), True)
    add("three_step_episode_ending_with_the_assistant", text_episode(3, final_assistant=True), False)
    add("two_consecutive_tool_turns", text_episode(1) + [{"role": "tool", "content": "Second observation."}], True)
    add("three_consecutive_tool_turns", text_episode(1) + [{"role": "tool", "content": "b"}, {"role": "tool", "content": "c"}], True)
    add("unicode_everywhere", [{"role": "system", "content": UNICODE}, {"role": "user", "content": UNICODE},
                               {"role": "assistant", "content": protocol(UNICODE.replace("\\", "/"), call("finish", status="failed", summary=UNICODE))},
                               {"role": "tool", "content": UNICODE}], True)
    add("empty_user_content", [{"role": "system", "content": SYSTEM}, {"role": "user", "content": ""}], True)
    add("empty_assistant_content", text_episode(0) + [{"role": "assistant", "content": ""}, {"role": "tool", "content": "nothing"}], True)
    add("empty_tool_content", text_episode(0) + [{"role": "assistant", "content": protocol(*CALLS[0])}, {"role": "tool", "content": ""}], True)
    add("system_only_with_generation_prompt", [{"role": "system", "content": SYSTEM}], True)
    add("system_only_without_generation_prompt", [{"role": "system", "content": SYSTEM}], False)
    add("assistant_first_gets_the_default_system_prompt", [{"role": "assistant", "content": "I start."}], False)
    add("tool_first_gets_the_default_system_prompt", [{"role": "tool", "content": "obs"}, {"role": "user", "content": "go"}], True)
    add("template_syntax_in_content_is_literal", [{"role": "user", "content": "{{ messages }} {% if %} <|im_start|>x<|im_end|>\n\n"}], True)
    add("a_later_system_message_renders_in_place", text_episode(1) + [{"role": "system", "content": "Second system note."}], True)
    add("two_user_queries", text_episode(1, final_assistant=True) + [{"role": "user", "content": "Now the left kidney."}], True)
    add("reasoning_with_newlines", [{"role": "user", "content": "q"},
                                    {"role": "assistant", "content": "<think>\nline one\nline two\n</think>\n\n<tool>{}</tool>"}], False)
    add("quotes_backslashes_and_tabs", [{"role": "user", "content": "say \"hi\"\\n\ttab \r\n crlf"}], True)
    return c


def qwen3_conversations():
    c = []

    def add(name, messages, gen, tools=None, thinking=None, catalog=False):
        c.append({"name": name, "messages": messages, "tools": tools, "tools_from_catalog": catalog,
                  "add_generation_prompt": gen, "enable_thinking": thinking})

    cat = catalog_tools()
    # the paper's protocol as the assistant's text
    add("system_and_user_with_generation_prompt", text_episode(0), True)
    add("generation_prompt_with_thinking_disabled", text_episode(0), True, thinking=False)
    add("generation_prompt_with_thinking_enabled_explicitly", text_episode(0), True, thinking=True)
    add("no_system_message", [{"role": "user", "content": "Hello"}], True)
    add("protocol_one_step", text_episode(1), True)
    add("protocol_three_steps", text_episode(3), True)
    add("protocol_three_steps_ending_with_the_assistant", text_episode(3, final_assistant=True), False)
    add("protocol_thinking_off_two_steps", text_episode(2, thinking=False), True, thinking=False)
    add("protocol_thinking_off_ending_with_the_assistant", text_episode(2, final_assistant=True, thinking=False), False, thinking=False)
    add("plain_content_history_turn_loses_its_empty_think_block",
        text_episode(0) + [{"role": "assistant", "content": "<tool>{}</tool>"}, {"role": "tool", "content": "ok"},
                           {"role": "assistant", "content": "<tool>{}</tool>"}], False)
    add("empty_reasoning_in_history_is_dropped_but_newline_reasoning_is_kept",
        text_episode(0) + [{"role": "assistant", "content": "<think></think><tool>{}</tool>"}, {"role": "tool", "content": "a"},
                           {"role": "assistant", "content": "<tool>{}</tool>", "reasoning_content": "\n"}, {"role": "tool", "content": "b"}], True)
    add("two_consecutive_tool_results_are_merged", text_episode(1) + [{"role": "tool", "content": "Second observation."}], True)
    add("three_consecutive_tool_results_then_assistant",
        text_episode(1) + [{"role": "tool", "content": "b"}, {"role": "tool", "content": "c"},
                           {"role": "assistant", "content": protocol(*CALLS[1])}], False)
    add("reasoning_before_the_last_user_query_is_dropped",
        text_episode(1, final_assistant=True) + [{"role": "user", "content": "Now the left kidney."},
                                                 {"role": "assistant", "content": protocol(*CALLS[0])}], True)
    add("a_user_turn_that_is_a_tool_response_is_not_a_query",
        text_episode(0) + [{"role": "assistant", "content": protocol(*CALLS[0])},
                           {"role": "user", "content": "<tool_response>\nmanual\n</tool_response>"},
                           {"role": "assistant", "content": protocol(*CALLS[1])}], True)
    add("reasoning_and_content_newlines_are_stripped",
        [{"role": "user", "content": "q"},
         {"role": "assistant", "content": "<think>\n\n  spaced reasoning \n\n</think>\n\n\n<tool>{}</tool>\n"},
         {"role": "tool", "content": "o"}], True)
    add("content_with_two_think_closings",
        [{"role": "user", "content": "q"}, {"role": "assistant", "content": "<think>a</think>b<think>c</think>d"},
         {"role": "tool", "content": "o"}, {"role": "assistant", "content": "x</think>y"}], False)
    add("assistant_without_a_user_query_keeps_no_reasoning",
        [{"role": "system", "content": SYSTEM}, {"role": "assistant", "content": "<think>r</think>c"}], True)
    add("a_later_system_message_renders_as_a_turn", text_episode(1) + [{"role": "system", "content": "Second note."}], True)
    add("unicode_everywhere", [{"role": "system", "content": UNICODE}, {"role": "user", "content": UNICODE},
                               {"role": "assistant", "content": protocol(UNICODE.replace("\\", "/"), call("finish", status="failed", summary=UNICODE))},
                               {"role": "tool", "content": UNICODE}], True)
    add("empty_contents", [{"role": "system", "content": ""}, {"role": "user", "content": ""},
                           {"role": "assistant", "content": ""}, {"role": "tool", "content": ""}], True)
    add("empty_last_assistant_renders_an_empty_think_block", [{"role": "user", "content": "q"}, {"role": "assistant", "content": ""}], False)
    # Qwen3's own tool-call convention
    add("tools_in_the_system_prompt", text_episode(0), True, tools=TOOLS_SMALL)
    add("tools_without_a_system_message", [{"role": "user", "content": "Hello"}], True, tools=TOOLS_SMALL)
    add("catalog_tools_in_the_system_prompt", tool_call_episode(0), True, tools=cat, catalog=True)
    add("tool_calls_one_step", tool_call_episode(1), True, tools=cat, catalog=True)
    add("tool_calls_three_steps_ending_with_the_assistant", tool_call_episode(3, final_assistant=True), False, tools=cat, catalog=True)
    add("tool_calls_thinking_off", tool_call_episode(2, thinking=False), True, tools=cat, thinking=False, catalog=True)
    add("tool_calls_thinking_off_ending_with_the_assistant", tool_call_episode(1, final_assistant=True, thinking=False), False,
        tools=cat, thinking=False, catalog=True)
    add("tool_calls_with_think_text_in_content",
        [{"role": "user", "content": "q"},
         {"role": "assistant", "content": "<think>Check contact.</think>", "tool_calls": [{"type": "function", "function": call("adjust_contact", min_confidence=0.6)}]},
         {"role": "tool", "content": "ok"}], True, tools=TOOLS_SMALL)
    add("tool_calls_after_visible_content_start_on_a_new_line",
        [{"role": "user", "content": "q"},
         {"role": "assistant", "content": "Let me ask the patient.", "tool_calls": [{"type": "function", "function": call("voice_guidance", instruction="breath_hold")}]}],
        False, tools=TOOLS_SMALL)
    add("two_tool_calls_in_one_message_and_two_results",
        [{"role": "user", "content": "q"},
         {"role": "assistant", "content": "", "reasoning_content": "Two at once.",
          "tool_calls": [{"type": "function", "function": call("voice_guidance", instruction="breath_hold", duration_s=10)},
                         {"type": "function", "function": call("voice_guidance", instruction="breathe_normally")}]},
         {"role": "tool", "content": "said 1"}, {"role": "tool", "content": "said 2"}], True, tools=TOOLS_SMALL)
    add("tool_call_arguments_given_as_a_string",
        [{"role": "user", "content": "q"},
         {"role": "assistant", "content": "", "tool_calls": [{"type": "function", "function": {"name": "finish", "arguments": "{\"status\":\"failed\"}"}}]}],
        False, tools=TOOLS_SMALL)
    add("tool_call_arguments_with_numbers_nesting_and_unicode",
        [{"role": "user", "content": "q"},
         {"role": "assistant", "content": "", "reasoning_content": "",
          "tool_calls": [{"type": "function", "function": {"name": "probe", "arguments": {
              "force_n": 5.0, "speed_mm_s": 12.5, "tiny": 1e-05, "big": 12345678901234, "neg": -0.25,
              "list": [1, 2.5, "a", None, True], "nested": {"b": False, "a": None}, "text": UNICODE}}}]}],
        False, tools=TOOLS_SMALL)
    add("tool_call_without_function_wrapper", [{"role": "user", "content": "q"},
                                               {"role": "assistant", "content": "", "tool_calls": [call("finish", status="success")]}],
        False, tools=TOOLS_SMALL)
    return c


def render(tok, template, conv):
    kwargs = {}
    if conv.get("enable_thinking") is not None:
        kwargs["enable_thinking"] = conv["enable_thinking"]
    return tok.apply_chat_template(conv["messages"], tools=conv.get("tools"), chat_template=template, tokenize=False,
                                   add_generation_prompt=conv["add_generation_prompt"], **kwargs)


def write(path, model, source, template, conversations, tok):
    for conv in conversations:
        conv["messages"] = sorted_keys(conv["messages"])
        if conv.get("tools") is not None:
            conv["tools"] = sorted_keys(conv["tools"])
        conv["expected"] = render(tok, template, conv)
    names = [c["name"] for c in conversations]
    assert len(names) == len(set(names)), "conversation names must be unique"
    doc = {"model": model, "template_source": source,
           "template_sha256": hashlib.sha256(template.encode("utf-8")).hexdigest(),
           "generator": "scripts/make_chat_fixtures.py with transformers %s" % transformers.__version__,
           "chat_template": template, "conversations": conversations}
    with open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, ensure_ascii=False, indent=1)
        f.write("\n")
    print("%s: %d conversations" % (os.path.relpath(path, ROOT), len(conversations)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gguf", default=os.path.join(ROOT, "models", "smollm2", "SmolLM2-135M-Instruct.Q4_1.gguf"))
    ap.add_argument("--qwen3", default=os.path.join(ROOT, "..", "shared", "fixtures", "qwen3-tokenizer"))
    ap.add_argument("--check", help="compare the renderings in this JSON file with transformers instead of writing fixtures")
    a = ap.parse_args()
    field = gguf.GGUFReader(a.gguf).fields["tokenizer.chat_template"]
    smollm2 = bytes(field.parts[field.data[0]]).decode("utf-8")
    with open(os.path.join(a.qwen3, "tokenizer_config.json"), encoding="utf-8") as f:
        qwen3 = json.load(f)["chat_template"]
    tok = PreTrainedTokenizerFast(tokenizer_file=os.path.join(a.qwen3, "tokenizer.json"))
    if a.check:
        with open(a.check, encoding="utf-8") as f:
            items = json.load(f)
        bad = [i["name"] for i in items if render(tok, {"smollm2": smollm2, "qwen3": qwen3}[i["template"]], i) != i["expected"]]
        for name in bad:
            print("mismatch:", name)
        print("%d of %d renderings match transformers" % (len(items) - len(bad), len(items)))
        raise SystemExit(1 if bad else 0)
    os.makedirs(OUT, exist_ok=True)
    write(os.path.join(OUT, "smollm2.json"), "HuggingFaceTB/SmolLM2-135M-Instruct",
          "GGUF metadata tokenizer.chat_template of SmolLM2-135M-Instruct.Q4_1.gguf", smollm2, smollm2_conversations(), tok)
    write(os.path.join(OUT, "qwen3.json"), "Qwen3 (tokenizer_config.json of the Qwen3 family)",
          "tokenizer_config.json chat_template (../shared/fixtures/qwen3-tokenizer)", qwen3, qwen3_conversations(), tok)


if __name__ == "__main__":
    main()

// Tests of the shared chat template: both forms, history windowing, OpenAI message form, target format, and
// append-only episodes in every chat format (the model formats' byte-exactness: model_chat_format_test.cpp).
#include <gtest/gtest.h>

#include "common/config.h"
#include "common/text.h"
#include "datasets/chat_template.h"
#include "reward/catalog.h"
#include "reward/protocol.h"

using namespace russ;
using nlohmann::json;

namespace {
const ToolCatalog& catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  return c;
}
PromptInput input(size_t turns) {
  PromptInput in{"scan the right kidney", "Guideline: Right kidney\n1. Capture.\n2. Plan.\n", {}};
  for (size_t i = 0; i < turns; ++i)
    in.history.push_back({render_response("step " + std::to_string(i), ToolCall{"finish", {{"status", "failed"}}}),
                          "observation " + std::to_string(i)});
  return in;
}

// Every form × chat format × answer convention × thinking setting the template accepts.
std::vector<ChatTemplateConfig> every_config() {
  std::vector<ChatTemplateConfig> out;
  for (const char* form : {"compact", "full"}) {
    out.push_back({form, 0});
    out.push_back({form, 0, "smollm2"});
    out.push_back({form, 0, "qwen3"});
    out.push_back({form, 0, "qwen3", "protocol", false});
  }
  out.push_back({"full", 0, "qwen3", "tool_calls"});
  out.push_back({"full", 0, "qwen3", "tool_calls", false});
  return out;
}

// Responses a model may write: with reasoning, with empty reasoning, without a think block, without a call.
PromptInput awkward_input() {
  PromptInput in = input(1);
  in.history.push_back({"<think></think>" + render_tool_block(ToolCall{"finish", {{"status", "success"}}}), "empty reasoning"});
  in.history.push_back({render_tool_block(ToolCall{"finish", {{"status", "failed"}}}), "no think block"});
  in.history.push_back({"<think>\nnewlines\n</think>\n\n" + render_tool_block(ToolCall{"finish", {}}), "newlines"});
  in.history.push_back({"I will not call a tool.", "no call"});
  in.history.push_back({render_response("again", ToolCall{"finish", {{"status", "failed"}}}), "last"});
  return in;
}

}  // namespace

TEST(ChatTemplate, CompactPromptIsChatMlEndingWithAssistantPrefix) {
  ChatTemplate t({"compact", 0}, catalog().openai_tools());
  const std::string p = t.render_prompt(input(1));
  EXPECT_EQ(p.rfind("<|im_start|>assistant\n"), p.size() - 22);
  EXPECT_NE(p.find("<|im_start|>user\nTask: scan the right kidney\n\nGuideline: Right kidney"), std::string::npos);
  EXPECT_NE(p.find("<|im_start|>tool\nobservation 0<|im_end|>"), std::string::npos);
  EXPECT_NE(p.find("<|im_start|>assistant\n<think>step 0</think><tool>{\"name\": \"finish\""), std::string::npos);
  EXPECT_EQ(p.find("\"plan_trajectory\""), std::string::npos) << "compact form has no JSON catalog";
  EXPECT_NE(p.find("Tools: plan_trajectory(end, organ, probe_orientation, side, start); execute_robot(purpose, speed_mm_s, target, force_n?, pose?)"),
            std::string::npos) << p;
  EXPECT_EQ(t.version(), "russ-compact-v1");
}

TEST(ChatTemplate, FullPromptCarriesTheCatalogAndToolResponses) {
  ChatTemplate t({"full", 0}, catalog().openai_tools());
  const std::string p = t.render_prompt(input(2));
  EXPECT_NE(p.find("<tools>\n{"), std::string::npos);
  for (const auto& name : catalog().names()) EXPECT_NE(p.find("\"" + name + "\""), std::string::npos) << name;
  EXPECT_NE(p.find("<|im_start|>user\n<tool_response>\nobservation 1\n</tool_response><|im_end|>"), std::string::npos);
  EXPECT_NE(p.find("step 1"), std::string::npos) << "full form keeps earlier reasoning";
  EXPECT_EQ(t.version(), "russ-full-v1");
}

TEST(ChatTemplate, EpisodePromptsAreAppendOnly) {
  for (const ChatTemplateConfig& cfg : every_config()) {
    ChatTemplate t(cfg, catalog().openai_tools());
    for (const PromptInput& full : {input(4), awkward_input()}) {
      for (size_t k = 0; k + 1 < full.history.size(); ++k) {
        PromptInput before = full, after = full;
        before.history.resize(k);
        after.history.resize(k + 1);
        // prompt k + its target (+ the observation turn) is a prefix of prompt k+1
        const std::string a = t.render_prompt(before) + t.render_target(full.history[k].response);
        const std::string b = t.render_prompt(after);
        EXPECT_EQ(b.compare(0, a.size(), a), 0) << t.version() << " step " << k << "\n" << a << "\n----\n" << b;
      }
    }
  }
}

TEST(ChatTemplate, HistoryWindowKeepsTheMostRecentTurns) {
  ChatTemplate t({"compact", 2}, catalog().openai_tools());
  const auto msgs = t.messages(input(5));
  ASSERT_EQ(msgs.size(), 2u + 2 * 2);
  EXPECT_EQ(msgs.back().content, "observation 4");
  EXPECT_NE(msgs[1].content.find("(3 earlier steps not shown)"), std::string::npos);
  EXPECT_EQ(t.version(), "russ-compact-v1-h2");
}

TEST(ChatTemplate, OpenAiMessagesUseToolCallsAndToolRole) {
  ChatTemplate t({"full", 0}, catalog().openai_tools());
  const json m = t.openai_messages(input(1));
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m[2]["role"], "assistant");
  EXPECT_EQ(m[2]["tool_calls"][0]["function"]["name"], "finish");
  EXPECT_EQ(json::parse(m[2]["tool_calls"][0]["function"]["arguments"].get<std::string>())["status"], "failed");
  EXPECT_EQ(m[3]["role"], "tool");
  EXPECT_EQ(m[3]["tool_call_id"], m[2]["tool_calls"][0]["id"]);
  const ChatMessage back = ChatMessage::from_openai(m[2]);
  ASSERT_TRUE(back.tool_call);
  EXPECT_EQ(back.tool_call->arguments["status"], "failed");
}

TEST(ChatTemplate, FromOpenAiRejectsMalformedMessages) {
  EXPECT_THROW(ChatMessage::from_openai(json{{"content", "x"}}), Error);
  EXPECT_THROW(ChatMessage::from_openai(json{{"role", "robot"}, {"content", "x"}}), Error);
  EXPECT_THROW(ChatMessage::from_openai(json{{"role", "user"}, {"content", 5}}), Error);
  EXPECT_THROW(ChatMessage::from_openai(json::parse(R"({"role":"assistant","tool_calls":[{"function":{"name":"f","arguments":"{bad"}}]})")), Error);
  EXPECT_EQ(ChatMessage::from_openai(json::parse(R"({"role":"user","content":[{"type":"text","text":"a"},{"type":"text","text":"b"}]})")).content, "ab");
}

TEST(ChatTemplate, TargetEndsWithEndOfTurnAndSpecialTokensAreListed) {
  ChatTemplate t({"compact", 0}, catalog().openai_tools());
  EXPECT_EQ(t.render_target("<think>a</think><tool>{}</tool>"), "<think>a</think><tool>{}</tool><|im_end|>");
  const auto sp = ChatTemplate::special_tokens();
  for (const char* tok : {"<|im_start|>", "<|im_end|>", "<think>", "</think>", "<tool>", "</tool>"})
    EXPECT_NE(std::find(sp.begin(), sp.end(), tok), sp.end()) << tok;
  EXPECT_THROW(ChatTemplate({"tiny", 0}, json::array()), Error);
}

namespace {
// The model's own template over `msgs`, as apply_chat_template would render them.
std::string render_with_model_template(const ChatTemplate& t, const ChatTemplateConfig& cfg,
                                       const std::vector<TemplateMessage>& msgs, bool add_generation_prompt) {
  if (t.format() == ChatFormat::SmolLM2) return render_smollm2_chat(msgs, add_generation_prompt);
  return render_qwen3_chat(msgs, t.model_tools(), add_generation_prompt, cfg.enable_thinking);
}
}  // namespace

TEST(ChatTemplate, ModelFormatPromptIsTheModelTemplateOverItsMessages) {
  for (const ChatTemplateConfig& cfg : every_config()) {
    ChatTemplate t(cfg, catalog().openai_tools());
    if (t.format() == ChatFormat::Russ) continue;
    const PromptInput full = awkward_input();
    for (size_t k = 0; k < full.history.size(); ++k) {
      PromptInput in = full;
      in.history.resize(k);
      const std::vector<TemplateMessage> msgs = t.model_messages(in);
      EXPECT_EQ(t.render_prompt(in), render_with_model_template(t, cfg, msgs, true)) << t.version() << " step " << k;
      // prompt + target = the conversation with the response, rendered without a generation prompt
      std::vector<TemplateMessage> with = msgs;
      with.push_back(t.model_assistant_message(full.history[k].response));
      EXPECT_EQ(t.render_prompt(in) + t.render_target(full.history[k].response), render_with_model_template(t, cfg, with, false))
          << t.version() << " step " << k;
    }
  }
}

TEST(ChatTemplate, SmolLM2TargetIsTheResponseClosedWithItsEndOfTurnLine) {
  ChatTemplate t({"compact", 0, "smollm2"}, catalog().openai_tools());
  const std::string r = input(1).history[0].response;
  EXPECT_EQ(t.render_target(r), r + "<|im_end|>\n");
  EXPECT_EQ(t.version(), "russ-compact-v1-smollm2");
  // prompts are the russ compact bytes: SmolLM2's template is ChatML with a "tool" role
  ChatTemplate russ({"compact", 0}, catalog().openai_tools());
  EXPECT_EQ(t.render_prompt(input(3)), russ.render_prompt(input(3)));
  // without a system message SmolLM2's template inserts its own
  EXPECT_EQ(t.render_chat({{"user", "hi", std::nullopt, ""}}),
            "<|im_start|>system\nYou are a helpful AI assistant named SmolLM, trained by Hugging Face<|im_end|>\n"
            "<|im_start|>user\nhi<|im_end|>\n<|im_start|>assistant\n");
}

TEST(ChatTemplate, Qwen3ProtocolTargetReRendersTheReasoningWithNewlines) {
  ChatTemplate t({"full", 0, "qwen3"}, catalog().openai_tools());
  const std::string call = render_tool_block(ToolCall{"finish", {{"status", "failed"}}});
  EXPECT_EQ(t.render_target("<think>step 0</think>" + call), "<think>\nstep 0\n</think>\n\n" + call + "<|im_end|>\n");
  EXPECT_EQ(t.render_target(call), "<think>\n\n</think>\n\n" + call + "<|im_end|>\n");
  const std::string p = t.render_prompt(input(2));
  EXPECT_NE(p.find("<|im_start|>assistant\n<think>\nstep 1\n</think>\n\n" + call + "<|im_end|>\n<|im_start|>user\n"
                   "<tool_response>\nobservation 1\n</tool_response><|im_end|>\n<|im_start|>assistant\n"),
            std::string::npos) << p;
  EXPECT_EQ(t.version(), "russ-full-v1-qwen3");
}

TEST(ChatTemplate, Qwen3ThinkingOffPromptsEndInTheEmptyThinkBlockAndTargetsCarryNoReasoning) {
  ChatTemplate t({"compact", 0, "qwen3", "protocol", false}, catalog().openai_tools());
  const std::string call = render_tool_block(ToolCall{"finish", {{"status", "failed"}}});
  const std::string p = t.render_prompt(input(1));
  EXPECT_TRUE(text::ends_with(p, "<|im_start|>assistant\n<think>\n\n</think>\n\n")) << p;
  EXPECT_EQ(p.find("step 0"), std::string::npos) << "thinking off shows no reasoning";
  EXPECT_NE(p.find("<|im_start|>assistant\n<think>\n\n</think>\n\n" + call + "<|im_end|>\n"), std::string::npos) << p;
  EXPECT_EQ(t.render_target("<think>step 0</think>" + call), call + "<|im_end|>\n");
  EXPECT_EQ(t.version(), "russ-compact-v1-qwen3-no-think");
}

TEST(ChatTemplate, Qwen3ToolCallsListTheCatalogAndAnswerInToolCallBlocks) {
  ChatTemplate t({"full", 0, "qwen3", "tool_calls"}, catalog().openai_tools());
  const std::string p = t.render_prompt(input(1));
  EXPECT_NE(p.find("call finish when the examination is complete or cannot be completed.\n\n# Tools\n\nYou may call one or more "
                   "functions to assist with the user query."), std::string::npos) << p;
  EXPECT_EQ(p.find("<tool></tool>"), std::string::npos) << "the tool_calls system prompt does not ask for the protocol";
  EXPECT_NE(p.find("{\"function\": {\"description\": "), std::string::npos) << "tools rendered with tojson, keys sorted";
  EXPECT_NE(p.find("<|im_start|>assistant\n<think>\nstep 0\n</think>\n\n<tool_call>\n{\"name\": \"finish\", \"arguments\": "
                   "{\"status\": \"failed\"}}\n</tool_call><|im_end|>\n"), std::string::npos) << p;
  EXPECT_EQ(t.render_target(render_response("why", ToolCall{"finish", {{"summary", "ok"}, {"status", "success"}}})),
            "<think>\nwhy\n</think>\n\n<tool_call>\n{\"name\": \"finish\", \"arguments\": {\"status\": \"success\", \"summary\": "
            "\"ok\"}}\n</tool_call><|im_end|>\n");
  EXPECT_TRUE(t.model_tools().is_array());
  // an assistant message in OpenAI form (reasoning + tool_call) renders as its protocol text does
  const ToolCall finish{"finish", {{"status", "failed"}}};
  EXPECT_EQ(t.render_chat({{"user", "q", std::nullopt, ""}, {"assistant", "why", finish, "call_0"}}),
            t.render_chat({{"user", "q", std::nullopt, ""}, {"assistant", render_response("why", finish), std::nullopt, ""}}));
  EXPECT_EQ(t.version(), "russ-full-v1-qwen3-tool-calls");
  ChatTemplate off({"full", 2, "qwen3", "tool_calls", false}, catalog().openai_tools());
  EXPECT_EQ(off.render_target(render_response("why", ToolCall{"finish", {{"status", "success"}}})),
            "<tool_call>\n{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}}\n</tool_call><|im_end|>\n");
  EXPECT_EQ(off.version(), "russ-full-v1-qwen3-tool-calls-no-think-h2");
}

TEST(ChatTemplate, GeneratedTextReadsBackAsTheProtocolAndReRendersAsGenerated) {
  for (const ChatTemplateConfig& cfg : every_config()) {
    ChatTemplate t(cfg, catalog().openai_tools());
    PromptInput in = input(0);
    for (int step = 0; step < 3; ++step) {
      const ToolCall call{"finish", {{"status", step % 2 ? "success" : "failed"}}};
      const std::string target = t.render_target(render_response("reason " + std::to_string(step), call));
      // what the model generates after the prompt: the target up to its end-of-turn marker
      const std::string generated = target.substr(0, target.find(ChatTemplate::kImEnd));
      const std::string back = t.to_protocol(generated);
      const ParsedResponse p = parse_response(back, &catalog());
      EXPECT_TRUE(p.valid()) << t.version() << ": " << back << " — " << p.error;
      ASSERT_TRUE(p.call) << t.version();
      EXPECT_EQ(*p.call, call);
      EXPECT_EQ(p.think, cfg.enable_thinking ? "reason " + std::to_string(step) : "") << t.version();
      // the history keeps the read-back text; the next prompt extends this one by exactly what was generated
      const std::string before = t.render_prompt(in);
      in.history.push_back({back, "observation"});
      const std::string next = t.render_prompt(in);
      EXPECT_EQ(next.compare(0, before.size() + target.size(), before + target), 0) << t.version() << "\n" << next;
    }
  }
  ChatTemplate russ({"compact", 0}, catalog().openai_tools());
  EXPECT_EQ(russ.to_protocol("<think>x</think><tool>{}</tool>"), "<think>x</think><tool>{}</tool>");
}

TEST(ChatTemplate, RejectsOptionsTheChatFormatDoesNotHave) {
  const json tools = catalog().openai_tools();
  EXPECT_THROW(ChatTemplate({"compact", 0, "llama"}, tools), Error);
  EXPECT_THROW(ChatTemplate({"compact", 0, "smollm2", "tool_calls"}, tools), Error);
  EXPECT_THROW(ChatTemplate({"compact", 0, "russ", "protocol", false}, tools), Error);
  EXPECT_THROW(ChatTemplate({"compact", 0, "qwen3", "tool_calls"}, tools), Error) << "tool_calls needs the full form";
  EXPECT_THROW(ChatTemplate({"full", 0, "qwen3", "xml"}, tools), Error);
}

TEST(ChatTemplate, ConfigJsonOmitsDefaultChatFormatKeysAndReadsBack) {
  EXPECT_EQ(to_json(ChatTemplateConfig{}), json::parse(R"({"form": "compact", "max_history_turns": 0})"));
  const ChatTemplateConfig q{"full", 3, "qwen3", "tool_calls", false};
  const json j = to_json(q);
  EXPECT_EQ(j, json::parse(R"({"form": "full", "max_history_turns": 3, "chat_format": "qwen3", "answer_format": "tool_calls",
                               "enable_thinking": false})"));
  const ChatTemplateConfig back = chat_template_config_from_json(j);
  EXPECT_EQ(ChatTemplate(back, json::array()).version(), ChatTemplate(q, json::array()).version());
  EXPECT_EQ(chat_template_config_from_json(json::parse(R"({"form": "full"})")).chat_format, "russ");
  const Document doc = parse_json_document(j.dump(), "chat_template.json");
  ConfigReader r(doc);
  ChatTemplateConfig read;
  read_config(r, read);
  r.finish();
  EXPECT_EQ(to_json(read), j);
  for (const char* bad : {R"({"chat_format": "gemma"})", R"({"chat_format": "smollm2", "enable_thinking": false})",
                          R"({"chat_format": "qwen3", "answer_format": "tool_calls"})"}) {
    const Document doc_bad = parse_json_document(bad, "bad.json");
    ConfigReader rb(doc_bad);
    ChatTemplateConfig c;
    EXPECT_THROW(read_config(rb, c), Error) << bad;
  }
}

// Tests of the shared chat template: both forms, history windowing, OpenAI message form, target format.
#include <gtest/gtest.h>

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
  for (const char* form : {"compact", "full"}) {
    ChatTemplate t({form, 0}, catalog().openai_tools());
    for (size_t k = 0; k + 1 < 4; ++k) {
      std::string a = t.render_prompt(input(k));
      const std::string b = t.render_prompt(input(k + 1));
      // prompt k + its target + the observation turn is a prefix of prompt k+1
      a += t.render_target(input(k + 1).history[k].response);
      EXPECT_EQ(b.compare(0, a.size(), a), 0) << form << " step " << k;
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

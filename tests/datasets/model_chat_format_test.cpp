// Tests that SmolLM2's and Qwen3's chat templates render byte for byte as Hugging Face transformers renders
// them (tests/data/chat/*.json, made by scripts/make_chat_fixtures.py from the models' own Jinja templates), and
// that the russ format still renders exactly as version 1 did (tests/data/chat/russ_v1.json).
#include <gtest/gtest.h>

#include "common/files.h"
#include "datasets/chat_template.h"
#include "tests/support/handbook.h"

using namespace russ;
using nlohmann::json;

namespace {

const ToolCatalog& catalog() { return russ::testing::default_handbook().catalog; }

json fixture(const std::string& name) { return json::parse(read_file(std::string(RUSS_TEST_DATA) + "/chat/" + name)); }

std::vector<TemplateMessage> messages_of(const json& conversation) {
  std::vector<TemplateMessage> out;
  for (const auto& m : conversation.at("messages")) out.push_back(TemplateMessage::from_json(m));
  return out;
}

// Renders every conversation of a fixture file with `render` and counts those that match transformers.
template <class Render>
void expect_every_conversation_matches(const std::string& file, Render render) {
  const json doc = fixture(file);
  size_t matched = 0, total = 0;
  for (const auto& c : doc.at("conversations")) {
    ++total;
    const std::string got = render(c), want = c.at("expected").get<std::string>();
    EXPECT_EQ(got, want) << file << ": " << c.at("name").get<std::string>();
    matched += got == want;
  }
  EXPECT_GE(total, 20u) << file;
  EXPECT_EQ(matched, total) << file;
  std::cout << file << ": " << matched << " of " << total << " conversations match transformers\n";
}

}  // namespace

TEST(ModelChatFormat, SmolLM2RendersEveryFixtureConversationAsTransformersDoes) {
  expect_every_conversation_matches("smollm2.json", [](const json& c) {
    return render_smollm2_chat(messages_of(c), c.at("add_generation_prompt").get<bool>());
  });
}

TEST(ModelChatFormat, Qwen3RendersEveryFixtureConversationAsTransformersDoes) {
  expect_every_conversation_matches("qwen3.json", [](const json& c) {
    if (c.value("tools_from_catalog", false)) {
      EXPECT_EQ(c.at("tools"), catalog().openai_tools()) << "rerun scripts/make_chat_fixtures.py after a catalog change";
    }
    const json& thinking = c.at("enable_thinking");
    return render_qwen3_chat(messages_of(c), c.at("tools"), c.at("add_generation_prompt").get<bool>(),
                             thinking.is_null() || thinking.get<bool>());
  });
}

TEST(ModelChatFormat, TemplateMessagesReadTheHuggingFaceFormAndRejectNullContent) {
  const TemplateMessage m = TemplateMessage::from_json(json::parse(
      R"({"role": "assistant", "content": "", "reasoning_content": "r",
          "tool_calls": [{"type": "function", "function": {"name": "finish", "arguments": {"status": "failed"}}},
                         {"name": "finish", "arguments": "{\"status\":\"success\"}"}]})"));
  ASSERT_EQ(m.tool_calls.size(), 2u);
  EXPECT_EQ(m.tool_calls[0].arguments["status"], "failed");
  EXPECT_EQ(m.tool_calls[1].arguments, "{\"status\":\"success\"}") << "string arguments are kept verbatim";
  EXPECT_EQ(TemplateMessage::from_json(m.to_json()).to_json(), m.to_json());
  EXPECT_THROW(TemplateMessage::from_json(json::parse(R"({"role": "assistant", "content": null})")), Error);
  EXPECT_THROW(TemplateMessage::from_json(json::parse(R"({"role": "user"})")), Error);
  EXPECT_THROW(TemplateMessage::from_json(json::parse(R"({"role": "assistant", "content": "", "tool_calls": [{"name": "f"}]})")), Error);
}

TEST(ModelChatFormat, RussFormatRendersExactlyAsVersion1) {
  const json doc = fixture("russ_v1.json");
  PromptInput full{doc.at("query"), doc.at("guideline"), {}};
  for (const auto& h : doc.at("history")) full.history.push_back({h.at("response"), h.at("observation")});
  std::vector<ChatMessage> chat;
  for (const auto& m : doc.at("chat_messages")) chat.push_back({m.at("role"), m.at("content"), std::nullopt, ""});
  size_t checked = 0;
  for (const auto& c : doc.at("cases")) {
    const ChatTemplate t({c.at("form").get<std::string>(), c.at("max_history_turns").get<int>()}, catalog().openai_tools());
    if (c.contains("chat")) {
      EXPECT_EQ(t.render_chat(chat), c.at("chat").get<std::string>());
      ++checked;
      continue;
    }
    PromptInput in = full;
    const size_t k = c.at("steps").get<size_t>();
    in.history.resize(k);
    const std::string where = t.version() + " step " + std::to_string(k);
    EXPECT_EQ(t.version(), c.at("version").get<std::string>()) << where;
    EXPECT_EQ(t.render_prompt(in), c.at("prompt").get<std::string>()) << where;
    if (c.contains("target")) {
      EXPECT_EQ(t.render_target(full.history[k].response), c.at("target").get<std::string>()) << where;
    }
    ++checked;
  }
  EXPECT_GT(checked, 20u);
}

// Conversion of trace episodes to and from the per-step JSONL chat records.
#include "datasets/trace.h"

#include "common/error.h"
#include "common/json_util.h"
#include "reward/protocol.h"

namespace russ {

using nlohmann::json;

PromptInput TraceEpisode::prompt_before(size_t turn) const {
  PromptInput in{query, guideline_text, {}};
  for (size_t i = 0; i < turn && i < turns.size(); ++i) in.history.push_back({turns[i].response, turns[i].observation});
  return in;
}

std::vector<json> episode_records(const TraceEpisode& ep, const ChatTemplate& tmpl) {
  std::vector<json> out;
  for (size_t k = 0; k < ep.turns.size(); ++k) {
    json messages = tmpl.openai_messages(ep.prompt_before(k));
    const ParsedResponse p = parse_response(ep.turns[k].response);
    messages.push_back(ChatMessage{"assistant", p.think, ep.turns[k].call, "call_" + std::to_string(k)}.to_openai());
    json meta = {{"episode", ep.id},
                 {"guideline", ep.guideline},
                 {"split", ep.split},
                 {"seed", ep.seed},
                 {"step", k},
                 {"steps", ep.turns.size()},
                 {"guideline_step", ep.turns[k].guideline_step},
                 {"branch", ep.turns[k].branch},
                 {"source", ep.turns[k].source},
                 {"template", tmpl.version()},
                 {"query", ep.query},
                 {"episode_success", ep.success}};
    if (!ep.values_redrawn.is_null()) meta["values_redrawn"] = ep.values_redrawn;
    if (!ep.names_relabelled.is_null()) meta["names_relabelled"] = ep.names_relabelled;
    if (!ep.structure_changed.is_null()) meta["structure_changed"] = ep.structure_changed;
    out.push_back({{"messages", messages}, {"tools", ep.tools}, {"metadata", meta}});
  }
  return out;
}

TraceExample parse_record(const json& rec, const std::string& where) {
  auto bad = [&](const std::string& what) { fail(where + ": " + what, "each line must be a russ trace record"); };
  if (!rec.is_object() || !rec.contains("messages") || !rec["messages"].is_array()) bad("no \"messages\" array");
  if (!rec.contains("metadata") || !rec["metadata"].is_object()) bad("no \"metadata\" object");
  const json& m = rec["messages"];
  if (m.size() < 3) bad("a record needs system, user and assistant messages");
  TraceExample ex;
  ex.metadata = rec["metadata"];
  ex.episode_id = ex.metadata.value("episode", "");
  ex.step = ex.metadata.value("step", 0u);
  std::vector<ChatMessage> msgs;
  try {
    for (const auto& j : m) msgs.push_back(ChatMessage::from_openai(j));
  } catch (const Error& e) {
    bad(e.bare_message());
  }
  if (msgs[0].role != "system" || msgs[1].role != "user") bad("messages must start with system then user");
  const std::string& u = msgs[1].content;
  const std::string prefix = "Task: ";
  const size_t sep = u.find("\n\n");
  if (u.compare(0, prefix.size(), prefix) != 0 || sep == std::string::npos) bad("the user message must be \"Task: …\\n\\n<guideline>\"");
  ex.prompt.query = u.substr(prefix.size(), sep - prefix.size());
  ex.prompt.guideline = u.substr(sep + 2);
  for (size_t i = 2; i + 1 < msgs.size(); i += 2) {
    if (msgs[i].role != "assistant" || !msgs[i].tool_call || msgs[i + 1].role != "tool") bad("history must alternate assistant tool calls and tool results");
    ex.prompt.history.push_back({render_response(msgs[i].content, *msgs[i].tool_call), msgs[i + 1].content});
  }
  const ChatMessage& last = msgs.back();
  if (last.role != "assistant" || !last.tool_call) bad("the last message must be the assistant's tool call");
  if (msgs.size() % 2 != 1) bad("unexpected message count");
  ex.call = *last.tool_call;
  ex.response = render_response(last.content, ex.call);
  return ex;
}

}  // namespace russ

// Episode packing (see packing.h).
#include "trainer/packing.h"

#include <map>

#include "common/error.h"
#include "common/files.h"
#include "common/text.h"

namespace russ::trainer {

size_t PackedEpisode::loss_tokens() const {
  size_t n = 0;
  for (uint8_t m : loss) n += m;
  return n;
}

PackedEpisode pack_episode(const TraceExample& last, const ChatTemplate& tmpl, const model::Tokenizer& tok, int max_len) {
  PackedEpisode out;
  out.id = last.episode_id;
  const size_t n = last.prompt.history.size() + 1;
  out.turns = n;
  std::string text;  // everything packed so far
  auto append = [&](const std::string& s, uint8_t mask) {
    for (int id : tok.encode(s)) {
      out.ids.push_back(id);
      out.loss.push_back(mask);
    }
    text += s;
  };
  for (size_t k = 0; k < n; ++k) {
    PromptInput p = last.prompt;
    p.history.resize(k);
    const std::string prompt = tmpl.render_prompt(p);
    if (prompt.compare(0, text.size(), text) != 0)
      fail("episode " + last.episode_id + ": the prompt of step " + std::to_string(k) +
           " does not extend the previous steps (windowed history cannot be packed)",
           "use chat_template.max_history_turns = 0 for SFT");
    append(prompt.substr(text.size()), 0);
    const std::string& response = k + 1 < n ? last.prompt.history[k].response : last.response;
    append(tmpl.render_target(response), 1);
  }
  if (max_len > 0 && out.ids.size() > static_cast<size_t>(max_len)) {
    out.ids.resize(max_len);
    out.loss.resize(max_len);
    out.truncated = true;
  }
  return out;
}

namespace {

// The last record of every episode in a trace file, in first-seen order (records of one episode share
// metadata.episode; the one with the highest step holds the whole conversation).
std::vector<nlohmann::json> last_records(const std::string& path) {
  const std::string data = read_file(path);
  std::vector<std::string> order;
  std::map<std::string, std::pair<size_t, nlohmann::json>> last;
  int line_no = 0;
  for (const auto& line : text::split(data, '\n')) {
    ++line_no;
    if (text::trim(line).empty()) continue;
    nlohmann::json rec;
    try {
      rec = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      fail(Location{path, line_no}, std::string("not a JSON line: ") + e.what());
    }
    const std::string ep = rec.value("/metadata/episode"_json_pointer, std::string());
    const size_t step = rec.value("/metadata/step"_json_pointer, size_t{0});
    if (ep.empty()) fail(Location{path, line_no}, "record has no metadata.episode");
    auto it = last.find(ep);
    if (it == last.end()) {
      order.push_back(ep);
      last.emplace(ep, std::make_pair(step, std::move(rec)));
    } else if (step >= it->second.first) {
      it->second = {step, std::move(rec)};
    }
  }
  if (order.empty()) fail(Location{path}, "no records", "build a dataset with `russ dataset build`");
  std::vector<nlohmann::json> out;
  out.reserve(order.size());
  for (const auto& ep : order) out.push_back(std::move(last.at(ep).second));
  return out;
}

// Visits (record, its template, its parsed example), checking the template version.
template <class F>
void for_each_episode(const std::string& path, const ChatTemplateConfig& tmpl_cfg, F&& f) {
  std::map<std::string, ChatTemplate> templates;  // by tools JSON
  for (const auto& rec : last_records(path)) {
    const nlohmann::json tools = rec.value("tools", nlohmann::json::array());
    auto t = templates.find(tools.dump());
    if (t == templates.end()) t = templates.emplace(tools.dump(), ChatTemplate(tmpl_cfg, tools)).first;
    const std::string ep = rec.value("/metadata/episode"_json_pointer, std::string());
    const std::string version = rec.value("/metadata/template"_json_pointer, std::string());
    if (!version.empty() && version != t->second.version())
      fail(Location{path}, "episode " + ep + " was rendered with template " + version + ", the config asks for " +
                               t->second.version(), "set chat_template to the dataset's form");
    f(t->second, parse_record(rec, path + " (episode " + ep + ")"));
  }
}

}  // namespace

std::vector<PackedEpisode> load_packed_episodes(const std::string& path, const ChatTemplateConfig& tmpl_cfg,
                                                const model::Tokenizer& tok, int max_len) {
  std::vector<PackedEpisode> out;
  for_each_episode(path, tmpl_cfg, [&](const ChatTemplate& t, const TraceExample& ex) {
    out.push_back(pack_episode(ex, t, tok, max_len));
  });
  return out;
}

std::vector<std::pair<std::string, std::string>> episode_texts(const std::string& path, const ChatTemplateConfig& tmpl_cfg) {
  std::vector<std::pair<std::string, std::string>> out;
  for_each_episode(path, tmpl_cfg, [&](const ChatTemplate& t, const TraceExample& ex) {
    out.emplace_back(ex.episode_id, t.render_prompt(ex.prompt) + t.render_target(ex.response));
  });
  return out;
}

}  // namespace russ::trainer

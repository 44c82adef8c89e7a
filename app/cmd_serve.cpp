// russ serve — a bundle's model behind the OpenAI-compatible HTTP API (runtime/openai_server.h).
#include <cstdlib>
#include <iostream>

#include "app/commands.h"
#include "guidelines/handbook.h"
#include "runtime/bundle_model.h"
#include "runtime/openai_server.h"

namespace russ::app {

void register_serve(CLI::App& app) {
  auto* s = app.add_subcommand("serve", "Serve a bundle's model over the OpenAI-compatible API (/v1/models, /v1/chat/completions)");
  static std::string bundle_dir, model_id;
  static rt::ServerOptions opt;
  s->add_option("--bundle", bundle_dir, "Bundle directory written by russ export")->required();
  s->add_option("--host", opt.host, "Address to bind (default 127.0.0.1: this machine only)");
  s->add_option("--port", opt.port, "Port (0 = any free port, printed)");
  s->add_option("--api-key", opt.api_key, "Require Authorization: Bearer KEY (default $RUSS_API_KEY, else none)");
  s->add_option("--max-body-bytes", opt.max_body_bytes, "Largest request body accepted (larger: 413)");
  s->add_option("--max-tokens", opt.max_tokens_limit, "Largest max_tokens a request may ask for");
  s->add_option("--max-messages", opt.max_messages, "Most messages per request");
  s->add_option("--threads", opt.threads, "HTTP connection workers (model calls are serialised)");
  s->add_option("--request-timeout", opt.request_timeout_s,
                "Seconds a request's headers and body may take to arrive; slower clients are disconnected");
  s->add_flag("--keep-client-system", opt.keep_client_system, "Use the client's system message instead of the bundle's");
  s->add_option("--model-id", model_id, "Model name in /v1/models (default russ-<stage>)");
  s->callback([] {
    if (opt.api_key.empty())
      if (const char* k = std::getenv("RUSS_API_KEY"); k && *k) opt.api_key = k;
    const rt::Bundle bundle = rt::open_bundle(bundle_dir);
    const Handbook hb = Handbook::load(bundle.handbook_dir());
    rt::ModelEngine engine(bundle, hb.catalog, model_id);
    rt::OpenAIServer server(engine, hb.catalog, opt);
    const int port = server.bind();
    std::cout << "serving " << engine.model_id() << " on http://" << opt.host << ":" << port << "/v1"
              << (opt.api_key.empty() ? " (no API key)" : " (API key required)") << std::endl;
    server.serve();
  });
}

}  // namespace russ::app

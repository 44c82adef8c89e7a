// russ guidelines subcommands.
#include "app/commands.h"

namespace russ::app {

void register_guidelines(CLI::App& app) { (void)app; }

}  // namespace russ::app

// kestrel margins (command_margins.cpp): its own header so that adding the command touches no
// header that every other command includes.
#pragma once

#include <CLI/CLI.hpp>

namespace kestrel::cli {

void register_margins(CLI::App& app);

}  // namespace kestrel::cli

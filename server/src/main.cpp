// herdlab: the command-line entry point.
#include <CLI/CLI.hpp>
#include <functional>
#include <iostream>
#include <utility>
#include <vector>

#include "cli_backup.h"
#include "cli_common.h"
#include "cli_calibrate.h"
#include "cli_evolve.h"
#include "cli_import.h"
#include "cli_run.h"
#include "cli_serve.h"
#include "cli_simulate.h"
#include "herdlab/jobs/provenance.h"

int main(int argc, char** argv) {
  CLI::App app{"herdlab: shepherding-swarm experiments (Box2D simulation, CMA-ES)"};
  app.set_version_flag("--version", herdlab::jobs::describe(herdlab::jobs::thisBuild()));
  app.require_subcommand(1);
  // each subcommand: its parsed App and the function that runs it
  std::vector<std::pair<CLI::App*, std::function<int()>>> commands;
  auto add = [&](std::function<int()> (*adder)(CLI::App&)) {
    auto run = adder(app);
    commands.emplace_back(app.get_subcommands({}).back(), std::move(run));
  };
  add(herdlab::cli::addSimulateCommand);
  add(herdlab::cli::addEvolveCommand);
  add(herdlab::cli::addRunCommand);
  add(herdlab::cli::addResumeCommand);
  add(herdlab::cli::addServeCommand);
  add(herdlab::cli::addImportCommand);
  add(herdlab::cli::addCalibrateCommand);
  add(herdlab::cli::addBackupCommand);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "herdlab: " << e.what() << "\n";
    return herdlab::cli::kExitUsage;
  }
  try {
    for (auto& [cmd, run] : commands)
      if (cmd->parsed()) return run();
    return herdlab::cli::kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "herdlab: " << e.what() << "\n";
    return herdlab::cli::kExitFailure;
  }
}

// `kvp export --pddl DOMAIN [PROBLEM]`: the deterministic fragment of a
// knowledge-level problem (KVP notation, PKS XML or PDDL) as classical PDDL.

#include <filesystem>
#include <fstream>
#include <iostream>

#include "cli/command.h"
#include "core/error.h"
#include "knowledge/parser.h"
#include "knowledge/pddl_export.h"

namespace kvp::cli {
namespace {

using namespace kvp::knowledge;

struct ExportOptions {
  std::vector<std::string> files;
  bool pddl = false;
  std::string out;
};

int runExport(const ExportOptions& o) {
  if (!o.pddl) throw ValidationError("say what to export: --pddl (the only format so far)");
  Task task = o.files.size() > 1 ? loadTask(o.files[0], o.files[1]) : loadTask(o.files[0]);
  PddlExport x = exportPddl(task.domain, task.problem);
  if (o.out.empty()) {
    std::cout << x.domain << "\n" << x.problem;
  } else {
    std::filesystem::create_directories(o.out);
    for (auto [name, text] : {std::pair{"domain.pddl", &x.domain}, std::pair{"problem.pddl", &x.problem}}) {
      std::filesystem::path p = std::filesystem::path(o.out) / name;
      std::ofstream f(p);
      f << *text;
      if (!f) throw IoError("cannot write " + p.string());
    }
    std::cerr << "wrote " << (std::filesystem::path(o.out) / "domain.pddl").string() << " and problem.pddl\n";
  }
  for (const auto& n : x.notes) std::cerr << "note: " << n << "\n";
  return kExitOk;
}

void addExportCommands(CLI::App& app, int& exit_code) {
  auto opts = std::make_shared<ExportOptions>();
  CLI::App* cmd =
      app.add_subcommand("export", "Write a problem in another format (--pddl: its deterministic fragment)");
  cmd->add_option("files", opts->files, "DOMAIN [PROBLEM]")->required()->expected(1, 2)->check(CLI::ExistingFile);
  cmd->add_flag("--pddl", opts->pddl,
                "classical PDDL: domain then problem on stdout, or domain.pddl and problem.pddl in --out");
  cmd->add_option("--out", opts->out, "a folder to write domain.pddl and problem.pddl into");
  cmd->callback([opts, &exit_code] { exit_code = runExport(*opts); });
}

Registrar registrar{"export", &addExportCommands};

}  // namespace
}  // namespace kvp::cli

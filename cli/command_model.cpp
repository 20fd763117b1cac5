/// \file
/// `covprop model export MODEL.yaml --dt DT --dir OUT` and `covprop model show MODEL.yaml`: a
/// YAML model's matrices (continuous and Van Loan discretized), its states and its block
/// sparsity (docs/model-files.md).

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/solvers/discretization.hpp"

namespace covprop::cli {
namespace {

struct ModelArgs {
  std::string path;
  std::string dt_text;
  std::string dir;
  bool json = false;
};

/// Which (row block, column block) pairs of F hold a nonzero entry.
std::vector<std::vector<bool>> BlockPattern(const LoadedModel& m) {
  const auto& blocks = m.blocks;
  std::vector<std::vector<bool>> nz(blocks.size(), std::vector<bool>(blocks.size(), false));
  for (size_t a = 0; a < blocks.size(); ++a)
    for (size_t b = 0; b < blocks.size(); ++b)
      if (blocks[a].size > 0 && blocks[b].size > 0)
        nz[a][b] = (m.model.F.block(blocks[a].offset, blocks[b].offset, blocks[a].size,
                                    blocks[b].size)
                        .array() != 0.0)
                       .any();
  return nz;
}

long long Nonzeros(const Matrix& M) { return (M.array() != 0.0).count(); }

int RunShow(const ModelArgs& args) {
  const LoadedModel m = LoadModelFile(args.path);
  const auto nz = BlockPattern(m);
  const LinearModel& L = m.model;
  if (args.json) {
    std::string blocks = "[";
    for (size_t b = 0; b < m.blocks.size(); ++b) {
      const ModelFileBlock& k = m.blocks[b];
      JsonObject o;
      o.Add("name", k.name).Add("type", k.type).Add("offset", static_cast<long long>(k.offset))
          .Add("states", static_cast<long long>(k.size))
          .Add("noises", static_cast<long long>(k.num_noises));
      std::vector<std::string> drives;
      for (size_t a = 0; a < m.blocks.size(); ++a)
        if (nz[a][b] && a != b) drives.push_back(m.blocks[a].name);
      o.Add("drives", drives);
      std::string s = o.Str();
      while (!s.empty() && s.back() == '\n') s.pop_back();
      blocks += (b ? ", " : "") + s;
    }
    blocks += "]";
    JsonObject json;
    json.Add("command", "model show")
        .Add("model", m.name)
        .Add("description", m.description)
        .Add("kind", m.discrete ? "discrete" : "continuous")
        .Add("n", static_cast<long long>(L.num_states()))
        .Add("noises", static_cast<long long>(L.num_noises()))
        .Add("outputs", static_cast<long long>(L.num_outputs()))
        .Add("num_blocks", static_cast<long long>(m.blocks.size()))
        .Add("nnz_F", Nonzeros(L.F))
        .Add("nnz_G", Nonzeros(L.G))
        .AddRaw("blocks", blocks)
        .AddRaw("states", JsonStringArray(L.states.names()))
        .AddRaw("noise_names", JsonStringArray(L.noise_names))
        .AddRaw("output_names", JsonStringArray(L.output_names))
        .Add("warnings", std::vector<std::string>{});
    std::cout << json.Str();
    return kExitSolved;
  }
  std::cout << "model " << m.name << (m.description.empty() ? "" : ": " + m.description) << "\n"
            << (m.discrete ? "discrete" : "continuous") << " time, " << L.num_states()
            << " states, " << L.num_noises() << " noises, " << L.num_outputs() << " outputs, "
            << m.blocks.size() << " blocks\n\n";
  size_t width = 5;
  for (const ModelFileBlock& b : m.blocks) width = std::max(width, b.name.size());
  std::cout << "  #  " << std::string(width - 5, ' ') << "block  type                        "
               "states  offset  noises\n";
  for (size_t b = 0; b < m.blocks.size(); ++b) {
    const ModelFileBlock& k = m.blocks[b];
    char line[256];
    std::snprintf(line, sizeof line, "%3zu  %*s  %-26s %7ld %7ld %7ld\n", b + 1,
                  static_cast<int>(width), k.name.c_str(), k.type.c_str(),
                  static_cast<long>(k.size), static_cast<long>(k.offset),
                  static_cast<long>(k.num_noises));
    std::cout << line;
  }
  std::cout << "\nblock sparsity of F (row block driven by column block; X nonzero, . zero):\n";
  const size_t nb = m.blocks.size();
  constexpr size_t kMaxMap = 60;
  if (nb <= kMaxMap) {
    std::cout << "     ";
    for (size_t b = 0; b < nb; ++b) std::cout << ((b + 1) % 10);
    std::cout << "\n";
    for (size_t a = 0; a < nb; ++a) {
      char label[32];
      std::snprintf(label, sizeof label, "%3zu  ", a + 1);
      std::cout << label;
      for (size_t b = 0; b < nb; ++b) std::cout << (nz[a][b] ? 'X' : '.');
      std::cout << "  " << m.blocks[a].name << "\n";
    }
  } else {
    std::cout << "  (" << nb << " blocks: map omitted; use --json)\n";
  }
  long long block_nnz = 0;
  for (size_t a = 0; a < nb; ++a)
    for (size_t b = 0; b < nb; ++b) block_nnz += nz[a][b] ? 1 : 0;
  const double n = static_cast<double>(L.num_states());
  std::cout << "\nnonzero blocks of F: " << block_nnz << " of " << nb * nb
            << "; nonzeros: F " << Nonzeros(L.F) << " ("
            << (n > 0 ? 100.0 * static_cast<double>(Nonzeros(L.F)) / (n * n) : 0.0)
            << "% dense), G " << Nonzeros(L.G) << ", H " << Nonzeros(L.H) << "\n";
  return kExitSolved;
}

int RunExport(const ModelArgs& args) {
  const double dt = ParsePositiveSeconds(args.dt_text, "--dt");
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(args.dir, ec) && !fs::is_directory(args.dir, ec))
    FailBadInput("--dir " + args.dir + ": exists and is not a directory");
  const fs::path parent = fs::path(args.dir).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec))
    FailBadInput("--dir " + args.dir + ": directory " + parent.string() + " does not exist");
  const LoadedModel m = LoadModelFile(args.path);
  const LinearModel& L = m.model;
  const Eigen::Index n = L.num_states();
  Matrix Phi, Qd;
  std::vector<std::string> warnings;
  double seconds = 0.0;
  std::string method = "van-loan";
  if (m.discrete) {
    // A discrete model already is (Phi, G Qd G').
    Phi = L.F;
    Qd = L.G * L.Qc * L.G.transpose();
    Qd = (0.5 * (Qd + Qd.transpose())).eval();
    method = "none (discrete model)";
    warnings.push_back("the model is discrete-time: Phi.mtx = F.mtx and Qd.mtx = G Qd G' "
                       "(--dt is not used)");
  } else if (n == 0) {
    Phi = Matrix(0, 0);
    Qd = Matrix(0, 0);
  } else {
    const DiscretizationSummary r =
        CallRejectingBadInput([&] { return Discretize(L.F, L.G, L.Qc, dt); });
    if (r.status != Status::kSuccess) {
      PrintError("discretization failed: " + r.message);
      return kExitFailure;
    }
    Phi = r.Phi;
    Qd = r.Qd;
    warnings = r.warnings;
    seconds = r.seconds;
  }
  fs::create_directories(args.dir, ec);
  if (ec) FailBadInput("--dir " + args.dir + ": cannot create (" + ec.message() + ")");
  std::vector<std::string> files;
  auto write = [&](const std::string& name, const Matrix& M) {
    const std::string p = (fs::path(args.dir) / name).string();
    WriteMatrixOrStdout(p, M);
    files.push_back(name);
  };
  write("F.mtx", L.F);
  write("G.mtx", L.G);
  write("Qc.mtx", L.Qc);
  write("Phi.mtx", Phi);
  write("Qd.mtx", Qd);
  if (L.num_outputs() > 0) {
    write("H.mtx", L.H);
    write("R.mtx", L.R);
  }
  write("P0.mtx", m.P0);
  std::string states;
  for (const std::string& name : L.states.names()) states += name + '\n';
  WriteTextFile((fs::path(args.dir) / "states.txt").string(), states);
  files.push_back("states.txt");
  for (const std::string& w : warnings) PrintWarning(w);
  if (args.json) {
    JsonObject json;
    json.Add("command", "model export")
        .Add("model", m.name)
        .Add("kind", m.discrete ? "discrete" : "continuous")
        .Add("n", static_cast<long long>(n))
        .Add("noises", static_cast<long long>(L.num_noises()))
        .Add("outputs", static_cast<long long>(L.num_outputs()))
        .Add("dt", dt)
        .Add("method", method)
        .Add("seconds", seconds)
        .Add("dir", args.dir)
        .Add("files", files)
        .Add("warnings", warnings);
    std::cout << json.Str();
  }
  return kExitSolved;
}

}  // namespace

CommandAction SetupModel(CLI::App* command) {
  auto args = std::make_shared<ModelArgs>();
  command->require_subcommand(1);
  CLI::App* exp = command->add_subcommand(
      "export", "write F, G, Qc, Phi, Qd (Van Loan at --dt), H, R, P0 and states.txt");
  exp->add_option("MODEL.yaml", args->path, "the YAML model file")
      ->required()
      ->check(NonEmptyFileName);
  exp->add_option("--dt", args->dt_text, "the sampling step in seconds: a finite number > 0")
      ->required();
  exp->add_option("--dir", args->dir, "output directory (created when missing)")
      ->required()
      ->check(NonEmptyFileName);
  exp->add_flag("--json", args->json, "print a JSON summary on standard output");
  CLI::App* show =
      command->add_subcommand("show", "print the blocks, the block sparsity of F and counts");
  show->add_option("MODEL.yaml", args->path, "the YAML model file")
      ->required()
      ->check(NonEmptyFileName);
  show->add_flag("--json", args->json, "print one JSON object instead of the text");
  command->footer("Exit status: 0 done, 1 failure (write error, overflow), 2 bad input "
                  "(model file errors name file, line and key).");
  return [args, exp, show]() -> int {
    if (exp->parsed()) return RunExport(*args);
    if (show->parsed()) return RunShow(*args);
    FailBadInput("model: give a subcommand: export or show");
  };
}

}  // namespace covprop::cli

// rgbd_log convert <uri> <out.klg>: any source as an ElasticFusion .klg log;
// rgbd_log export <uri> <dir>: any source in the ICL-NUIM / TUM layout.
#include <cstdio>
#include <memory>

#include "remote_server/sources/klg_log.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/sources/source_player.h"
#include "remote_server/sources/tum_layout_writer.h"
#include "remote_server/tools/rgbd_log/commands.h"

namespace fr::rgbd_log {
namespace {

int RunConvertOrExport(const std::string& uri, const std::string& out, const SourceCli& cli,
                       bool to_klg) {
  auto source = OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  const auto& k = (*source)->info().intrinsics;
  std::unique_ptr<KlgWriter> klg;
  std::unique_ptr<TumLayoutWriter> tum;
  if (to_klg) {
    auto w = KlgWriter::Create(out, k);
    if (!w.ok()) return Fail(w.status());
    klg = std::move(w).value();
  } else {
    auto w = TumLayoutWriter::Create(out, k);
    if (!w.ok()) return Fail(w.status());
    tum = std::move(w).value();
  }
  SourcePlayer player(source->get(), cli.playback, LogSkip);
  while (true) {
    auto frame = player.Next();
    if (!frame.ok()) {
      if (frame.status().code() == StatusCode::kOutOfRange) break;
      return Fail(frame.status());
    }
    const Status s = to_klg ? klg->Append(*frame) : tum->Append(*frame);
    if (!s.ok()) return Fail(s);
  }
  if (klg) {
    const Status s = klg->Close();
    if (!s.ok()) return Fail(s);
  }
  std::printf("wrote %lld frames to %s (%lld bad frames skipped)\n",
              static_cast<long long>(player.stats().frames_delivered), out.c_str(),
              static_cast<long long>(player.stats().frames_skipped));
  return 0;
}

struct ConvertArgs {
  std::string uri, out;
};

}  // namespace

Subcommand AddConvertCommand(CLI::App* app, SourceCli* cli) {
  auto args = std::make_shared<ConvertArgs>();
  auto* sub = app->add_subcommand("convert", "record a source as a .klg log");
  sub->add_option("uri", args->uri, "source URI")->required();
  sub->add_option("out", args->out, "output .klg file")->required();
  cli->AddTo(sub);
  return {sub, [args, cli] { return RunConvertOrExport(args->uri, args->out, *cli, true); }};
}

Subcommand AddExportCommand(CLI::App* app, SourceCli* cli) {
  auto args = std::make_shared<ConvertArgs>();
  auto* sub = app->add_subcommand("export", "write a source in the ICL-NUIM/TUM layout");
  sub->add_option("uri", args->uri, "source URI")->required();
  sub->add_option("dir", args->out, "output directory")->required();
  cli->AddTo(sub);
  return {sub, [args, cli] { return RunConvertOrExport(args->uri, args->out, *cli, false); }};
}

}  // namespace fr::rgbd_log

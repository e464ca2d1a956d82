// `mocap label IN.c3d|IN.trc [--markerset SET.json | --template LABELLED.c3d|.trc] [--out OUT.c3d|.trc]
//   [--write-markerset SET.json] [--report REPORT.json]`: labels an unlabelled export
// (capture/label_tracklets.h), writes the labelled markers atomically and the
// "label" stage of report.json beside the output.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/report.h"
#include "capture/label_tracklets.h"
#include "data/formats.h"
#include "data/io.h"
#include "data/model_files.h"

namespace mocap::app {
namespace {

namespace fs = std::filesystem;

struct Args {
  std::string in, out, markerset, templ, write_markerset, report;
};

std::string DefaultOut(const std::string& in) {
  const fs::path p(in);
  return (p.parent_path() / (p.stem().string() + ".labelled" + p.extension().string())).string();
}

// The model: a learnt-set JSON, a marker-set JSON on the built-in skeleton, a
// template take, or the built-in set.
Status LoadModel(const Args& a, LabelModel* model) {
  if (!a.templ.empty()) {
    MarkerTrajectories t;
    MOCAP_RETURN_IF_ERROR(ReadMarkerFile(a.templ, &t));
    // Unnamed leftovers of the template (`*N`) teach nothing.
    MarkerTrajectories named = t;
    named.labels.clear();
    std::vector<int> keep;
    for (int c = 0; c < t.num_markers(); ++c)
      if (!t.labels[c].empty() && t.labels[c][0] != '*') keep.push_back(c);
    named.Resize(t.num_frames, static_cast<int>(keep.size()));
    for (size_t k = 0; k < keep.size(); ++k) {
      named.labels[k] = t.labels[keep[k]];
      for (int f = 0; f < t.num_frames; ++f) {
        named.positions[named.Index(f, k)] = t.position(f, keep[k]);
        named.states[named.Index(f, k)] = t.state(f, keep[k]);
      }
    }
    if (Status s = LearnLabelModel(named, LearnModelOptions(), model); !s.ok())
      return FileError(a.templ, "", "cannot serve as a template: " + s.message());
    model->name = fs::path(a.templ).stem().string();
    return Status::Ok();
  }
  Skeleton skeleton;
  MOCAP_RETURN_IF_ERROR(LoadBuiltinSkeleton(&skeleton));
  MarkerSet set;
  if (a.markerset.empty()) {
    MOCAP_RETURN_IF_ERROR(LoadBuiltinMarkerSet(skeleton, &set));
  } else {
    std::string text;
    MOCAP_RETURN_IF_ERROR(ReadFileText(a.markerset, &text));
    if (IsLabelModelJson(text)) return ParseLabelModelJson(a.markerset, text, model);
    MOCAP_RETURN_IF_ERROR(ReadMarkerSetJson(a.markerset, skeleton, &set));
  }
  if (Status s = LabelModelFromMarkerSet(set, skeleton, model); !s.ok())
    return FileError(a.markerset.empty() ? "built-in marker set" : a.markerset, "", s.message());
  return Status::Ok();
}

nlohmann::json ReportEntry(const Args& a, const std::string& out, const MarkerTrajectories& in, const LabelModel& model,
                           const LabelTrackletsSummary& s, const LabelTrackletsResult& r) {
  nlohmann::json j;
  j["stage"] = "label";
  j["status"] = "ok";
  j["ok"] = true;
  j["source"] = a.in;
  j["markers_file"] = out;
  j["marker_set"] = !a.templ.empty() ? "template " + a.templ : (!a.markerset.empty() ? a.markerset : "built-in");
  j["frames"] = s.frames;
  j["columns_in"] = s.columns_in;
  j["tracklets"] = s.tracklets;
  j["tracklets_labelled"] = s.tracklets_labelled;
  j["samples_in"] = s.samples_in;
  j["samples_labelled"] = s.samples_labelled;
  j["labelled_fraction"] = s.samples_in > 0 ? static_cast<double>(s.samples_labelled) / s.samples_in : 0.0;
  j["jump_splits"] = s.jump_splits;
  j["verify_splits"] = s.verify_splits;
  j["start_frame"] = s.start_frame;
  j["start_labels"] = s.start_labels;
  j["leftover_columns"] = s.leftover_columns;
  j["per_marker"] = nlohmann::json::array();
  for (int l = 0; l < model.size(); ++l)
    j["per_marker"].push_back({{"label", model.labels[l]}, {"samples", s.samples_per_label[l]}});
  j["decisions"] = nlohmann::json::array();
  for (const LabelDecision& d : s.decisions)
    j["decisions"].push_back({{"what", d.what},
                              {"label", d.label},
                              {"column", d.column >= 0 && d.column < in.num_markers() ? in.labels[d.column] : ""},
                              {"first_frame", d.first_frame},
                              {"last_frame", d.last_frame}});
  // Per-sample confidence: each sample carries its tracklet's, in [0, 1]
  // (1 / (1 + the tracklet's mean squared misfit in tolerances)); listed per
  // labelled run of an input column.
  j["confidence_doc"] = "per labelled run of an input column: frames (indices into the take), label, confidence";
  j["runs"] = nlohmann::json::array();
  for (int c = 0; c < in.num_markers(); ++c) {
    int start = -1;
    for (int f = 0; f <= in.num_frames; ++f) {
      const size_t k = f < in.num_frames ? in.Index(f, c) : 0;
      const int label = f < in.num_frames ? r.sample_label[k] : -1;
      if (start >= 0 && (label != r.sample_label[in.Index(start, c)] ||
                         r.sample_confidence[k] != r.sample_confidence[in.Index(start, c)] || f == in.num_frames)) {
        j["runs"].push_back({{"column", in.labels[c]},
                             {"first_frame", start},
                             {"last_frame", f - 1},
                             {"label", model.labels[r.sample_label[in.Index(start, c)]]},
                             {"confidence", r.sample_confidence[in.Index(start, c)]}});
        start = -1;
      }
      if (start < 0 && label >= 0) start = f;
    }
  }
  return j;
}

int Run(const Args& a) {
  if (!a.markerset.empty() && !a.templ.empty())
    return ReportError("label: --markerset and --template: give one marker set, not both");
  const std::string out = a.out.empty() ? DefaultOut(a.in) : a.out;
  if (KindOfFile(out) != FileKind::kMarkers) return ReportError(out + ": output must be .c3d or .trc");
  if (KindOfFile(a.in) != FileKind::kMarkers) return ReportError(a.in + ": input must be .c3d or .trc");
  if (!a.templ.empty() && KindOfFile(a.templ) != FileKind::kMarkers)
    return ReportError(a.templ + ": a template must be a labelled .c3d or .trc");
  MarkerTrajectories in;
  if (Status s = ReadMarkerFile(a.in, &in); !s.ok()) return ReportError(s.message());
  LabelModel model;
  if (Status s = LoadModel(a, &model); !s.ok()) return ReportError(s.message());

  const bool tty = ::isatty(2);
  auto progress = [&](int pass, int passes) {
    if (!tty) return;
    std::fprintf(stderr, "\rlabel: pass %d / %d", pass, passes);
    std::fflush(stderr);
  };
  LabelTrackletsResult result;
  LabelTrackletsSummary summary;
  const Status status = LabelTracklets(in, model, LabelTrackletsOptions(), &result, &summary, progress);
  if (tty) std::fprintf(stderr, "\n");
  if (!status.ok()) {
    // Every failure here is the input's: no points, a coordinate that is not
    // finite, or a marker set that does not fit the take at all.
    const std::string& why = status.message();
    if (!a.templ.empty() && why.rfind("fewer than 4", 0) == 0)
      return ReportError(a.templ + ": fewer than 4 markers in common with " + a.in + ": " + why);
    if (!a.templ.empty() && why.rfind("only ", 0) == 0)
      return ReportError(a.templ + ": too few markers in common with " + a.in + ": " + why);
    return ReportError(a.in + ": " + status.message());
  }
  const std::string report = a.report.empty() ? (fs::path(out).parent_path() / "report.json").string() : a.report;
  if (Status s = WriteMarkerFile(out, result.markers); !s.ok()) return ReportError(s.message());
  if (!a.write_markerset.empty()) {
    const LabelModel& learnt = a.templ.empty() ? result.learnt : model;
    if (Status s = WriteFileAtomic(a.write_markerset, SerializeLabelModelJson(learnt)); !s.ok())
      return ReportError(s.message());
  }
  if (Status s = UpdateReportStage(report, ReportEntry(a, out, in, model, summary, result)); !s.ok())
    return ReportError(s.message());
  std::cout << summary.OneLine() << "\nwrote " << out << " (" << result.markers.num_markers() << " markers, "
            << result.markers.num_frames << " frames)"
            << (a.write_markerset.empty() ? std::string() : ", " + a.write_markerset) << " and " << report << "\n";
  return 0;
}

}  // namespace

void RegisterLabel(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "label",
      "Labels an unlabelled marker export (anonymous `*N` / `Unlabeled N` columns holding tracklets, ghosts, "
      "swapped tails) per sample, by the built-in CMU 41-marker set, a marker-set JSON, or a set learnt from a "
      "labelled take (--template). Writes the labelled markers (the set's names, leftovers as *N) and the "
      "\"label\" stage of report.json beside them: samples per marker, the identity decisions (tracklet split, swap "
      "repaired, relabel) with frames, and each labelled run's confidence");
  auto a = std::make_shared<Args>();
  cmd->add_option("IN", a->in, "Unlabelled markers, .c3d or .trc")->required();
  cmd->add_option("--out", a->out, "Labelled markers to write, .c3d or .trc (default IN.labelled.EXT; atomic)");
  cmd->add_option("--markerset", a->markerset,
                  "Marker-set JSON: the tree's format (segments on the built-in skeleton) or one written by "
                  "--write-markerset (default: the built-in CMU 41-marker set)");
  cmd->add_option("--template", a->templ,
                  "A labelled take (.c3d/.trc) of any marker set to learn the set from: rigid clusters, pairwise "
                  "distances, chirality");
  cmd->add_option("--write-markerset", a->write_markerset,
                  "Save the set learnt (from --template, else from this take) as JSON for --markerset");
  cmd->add_option("--report", a->report, "report.json to add the label stage to (default: beside --out)");
  cmd->callback([a, exit_code]() { *exit_code = Run(*a); });
}

}  // namespace mocap::app

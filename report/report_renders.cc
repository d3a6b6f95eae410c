// The render section of the session report: for a few frames spread over the sequence, the
// fitted surface seen from below the glass and from the side, coloured by the fit's contact
// labels; the scan beside it when there is a reconstruction; and, for fits with a deformation
// network (a linear-only surface beside the fitted one), the |deformation| heat map of
// sim/deformation_heatmap.h. All frames share one box, so their pictures compare directly.
#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/logging.h"
#include "core/mesh_io.h"
#include "fitting/subdivision.h"
#include "report/mesh_render.h"
#include "report/report_sections.h"
#include "report/svg_plot.h"
#include "sim/deformation_heatmap.h"

namespace footscan {

namespace {

const cv::Vec3b kContactColour(60, 60, 220);   // BGR red
const cv::Vec3b kFreeColour(215, 200, 180);    // BGR light steel blue
const cv::Vec3b kScanColour(200, 200, 200);

struct FrameMeshes {
  size_t record_index = 0;
  VertexMatrix surface;
  FaceMatrix surface_faces;
  std::vector<uint8_t> contact;        // per surface vertex
  std::optional<VertexMatrix> linear;  // the linear-only surface, same faces
  std::optional<TriMesh> scan;
};

// Indices of up to `count` records spread evenly over the fitted frames.
std::vector<size_t> ChooseFrames(const FitRun& fit, int count) {
  std::vector<size_t> ok;
  for (size_t i = 0; i < fit.records.size(); ++i) {
    if (fit.records[i].ok) ok.push_back(i);
  }
  if (count <= 0 || ok.empty()) return {};
  if (ok.size() <= static_cast<size_t>(count)) return ok;
  std::vector<size_t> chosen;
  for (int k = 0; k < count; ++k) {
    chosen.push_back(ok[static_cast<size_t>(std::lround(k * (ok.size() - 1.0) / (count - 1.0 + 1e-300)))]);
  }
  chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());
  return chosen;
}

// The contact labels of the surface's vertices: the model's labels carried through the Loop
// map (a surface vertex is in contact when its weights on contact vertices sum to >= 0.5).
std::vector<uint8_t> SurfaceContact(const FrameFitRecord& record, const TriMesh& model_mesh,
                                    int surface_vertices, int levels) {
  const FaceMatrix faces = MeshFaces(model_mesh);
  const int num_model = static_cast<int>(model_mesh.n_vertices());
  if (static_cast<int>(record.contact.size()) != num_model) {
    throw ParseError(fmt::format("frameset {}", record.frameset), "/contact",
                     fmt::format("{} labels, one per model vertex ({})", record.contact.size(), num_model));
  }
  const SubdivisionMap map = BuildLoopSubdivision(faces, num_model, levels);
  if (map.num_fine_vertices() != surface_vertices) {
    throw ParseError(fmt::format("frameset {}", record.frameset), "surface_mesh",
                     fmt::format("{} vertices ({} Loop levels of the model mesh), got {}",
                                 map.num_fine_vertices(), levels, surface_vertices));
  }
  VertexMatrix labels = VertexMatrix::Zero(num_model, 3);
  for (int v = 0; v < num_model; ++v) labels(v, 0) = record.contact[static_cast<size_t>(v)];
  const VertexMatrix fine = map.Apply(labels);
  std::vector<uint8_t> contact(static_cast<size_t>(surface_vertices));
  for (int v = 0; v < surface_vertices; ++v) contact[static_cast<size_t>(v)] = fine(v, 0) >= 0.5 ? 1 : 0;
  return contact;
}

FrameMeshes LoadFrame(const ReportContext& context, size_t index) {
  const FitRun& fit = *context.fit;
  const FrameFitRecord& record = fit.records[index];
  FrameMeshes frame;
  frame.record_index = index;
  const TriMesh surface = ReadFitMesh(fit, record.frameset, FitMeshKind::kSurface);
  const TriMesh model = ReadFitMesh(fit, record.frameset, FitMeshKind::kModel);
  frame.surface = MeshVertices(surface);
  frame.surface_faces = MeshFaces(surface);
  const int levels = fit.summary.value("surface_levels", 2);
  frame.contact = SurfaceContact(record, model, static_cast<int>(frame.surface.rows()), levels);
  const auto linear_path = FitMeshPath(fit, record.frameset, FitMeshKind::kLinearSurface);
  if (std::filesystem::exists(linear_path)) {
    VertexMatrix linear = MeshVertices(ReadMesh(linear_path));
    if (linear.rows() == frame.surface.rows()) frame.linear = std::move(linear);
  }
  if (context.recon) {
    const ReconFrameRecord* scan = context.recon->Find(record.frameset);
    if (scan && scan->status == ReconFrameStatus::kOk) frame.scan = ReadMesh(ReconMeshPath(*context.recon, *scan));
  }
  return frame;
}

std::vector<cv::Vec3b> ContactColours(const std::vector<uint8_t>& contact) {
  std::vector<cv::Vec3b> colours(contact.size());
  for (size_t v = 0; v < contact.size(); ++v) colours[v] = contact[v] ? kContactColour : kFreeColour;
  return colours;
}

// Sole view above side view, each with a caption strip.
cv::Mat SoleAndSide(const VertexMatrix& vertices, const FaceMatrix& faces, const std::vector<cv::Vec3b>& colours,
                    const MeshRenderOptions& options, const std::string& title) {
  const cv::Mat sole = RenderMesh(vertices, faces, colours, MeshView::kSole, options);
  const cv::Mat side = RenderMesh(vertices, faces, colours, MeshView::kSide, options);
  const int width = std::max(sole.cols, side.cols);
  cv::Mat picture(24 + sole.rows + side.rows, width, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(picture, title, {6, 17}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  sole.copyTo(picture(cv::Rect(0, 24, sole.cols, sole.rows)));
  side.copyTo(picture(cv::Rect(0, 24 + sole.rows, side.cols, side.rows)));
  return picture;
}

}  // namespace

HtmlSection RenderSection(ReportContext& context) {
  HtmlSection section{"renders", "Fitted meshes, contact and deformation", ""};
  const std::vector<size_t> chosen = ChooseFrames(*context.fit, context.options->max_render_frames);
  if (chosen.empty()) {
    context.notes.push_back("no fitted frame to render");
    return section;
  }
  std::vector<FrameMeshes> frames;
  Eigen::AlignedBox3d box;
  for (size_t index : chosen) {
    frames.push_back(LoadFrame(context, index));
    for (Eigen::Index v = 0; v < frames.back().surface.rows(); ++v) box.extend(Eigen::Vector3d(frames.back().surface.row(v)));
  }
  box.extend(box.min() - Eigen::Vector3d::Constant(0.005));
  box.extend(box.max() + Eigen::Vector3d::Constant(0.005));
  MeshRenderOptions render;
  render.pixels_per_mm = context.options->render_pixels_per_mm;
  render.bounds = box;
  section.html += "<p>Sole (seen from below the glass: world x to the right, y down) and side (from -y: x "
                  "to the right, z up) views of the fitted surface; <span style=\"color:#dc3c3c\">red</span>: "
                  "vertices the fit labels as touching the glass.</p>\n";
  bool any_deformation = false;
  nlohmann::json rendered = nlohmann::json::array();
  for (const FrameMeshes& frame : frames) {
    const FrameFitRecord& record = context.fit->records[frame.record_index];
    const double t = context.fit_times[frame.record_index];
    const std::string stem = fmt::format("frame-{:06d}", record.frameset);
    const std::string title = fmt::format("frameset {} (t = {:.3f} s)", record.frameset, t);
    std::string figures;
    const std::string fit_file = context.WritePng(
        stem + "-fit-contact.png",
        SoleAndSide(frame.surface, frame.surface_faces, ContactColours(frame.contact), render, "fit: " + title));
    figures += fmt::format("<figure><img src=\"{}\" alt=\"fit {}\"><figcaption>Fit, coloured by contact.</figcaption>"
                           "</figure>\n", fit_file, record.frameset);
    nlohmann::json files = {{"fit_contact", fit_file}};
    if (frame.scan) {
      const VertexMatrix vertices = MeshVertices(*frame.scan);
      const std::vector<cv::Vec3b> grey(static_cast<size_t>(vertices.rows()), kScanColour);
      const std::string scan_file = context.WritePng(
          stem + "-scan.png", SoleAndSide(vertices, MeshFaces(*frame.scan), grey, render, "scan: " + title));
      figures += fmt::format("<figure><img src=\"{}\" alt=\"scan {}\"><figcaption>The reconstructed scan.</figcaption>"
                             "</figure>\n", scan_file, record.frameset);
      files["scan"] = scan_file;
    }
    if (frame.linear) {
      any_deformation = true;
      DeformationHeatmapOptions heat;
      heat.pixels_per_mm = render.pixels_per_mm;
      const DeformationHeatmap map = MakeDeformationHeatmap(*frame.linear, frame.surface, frame.surface_faces,
                                                            frame.contact, heat);
      const std::string heat_file = context.WritePng(stem + "-deformation.png", ToCvMat(map.image));
      figures += fmt::format("<figure><img src=\"{}\" alt=\"deformation {}\"><figcaption>|deformation| = |fit - "
                             "linear-only fit|, max {:.2f} mm; white: contact outline.</figcaption></figure>\n",
                             heat_file, record.frameset, map.max_displacement_mm);
      files["deformation"] = heat_file;
      files["max_deformation_mm"] = map.max_displacement_mm;
    }
    section.html += "<div>\n" + figures + "</div>\n";
    rendered.push_back({{"frameset", record.frameset}, {"time_s", t}, {"files", files}});
    ++context.num_rendered_frames;
  }
  if (!any_deformation) {
    section.html += "<p>No deformation heat maps: the fit has no deformation network (no "
                    "frames/NNNNNN-linear-surface.ply beside the fitted surfaces).</p>\n";
  }
  context.data["renders"] = rendered;
  return section;
}

}  // namespace footscan

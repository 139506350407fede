#include "agent/images.h"

#include "base/png.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <span>

namespace agnav::agent {

Result<std::string> EncodeJpeg(const render::View& view, int quality,
                               const std::vector<Marker>& markers) {
  if (quality < 1 || quality > 100)
    return Status::InvalidArgument("jpeg_quality must be in [1, 100]");
  // The view is RGB; OpenCV encodes BGR.
  cv::Mat rgb(view.height, view.width, CV_8UC3, const_cast<uint8_t*>(view.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  // Markers: a white disc with a dark ring and the label, sized to the image.
  const int r = std::max(6, std::min(view.width, view.height) / 28);
  for (const Marker& m : markers) {
    const cv::Point c(static_cast<int>(std::lround(m.u * (view.width - 1))),
                      static_cast<int>(std::lround(m.v * (view.height - 1))));
    cv::circle(bgr, c, r, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
    cv::circle(bgr, c, r, cv::Scalar(40, 40, 200), 2, cv::LINE_AA);
    const std::string label = std::to_string(m.label);
    const double scale = r / 14.0;
    int base = 0;
    const cv::Size t = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base);
    cv::putText(bgr, label, c + cv::Point(-t.width / 2, t.height / 2), cv::FONT_HERSHEY_SIMPLEX,
                scale, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
  }
  std::vector<uchar> out;
  // (OpenCV 4.6 encodes colour JPEG 4:2:0 always.)
  const std::vector<int> params = {cv::IMWRITE_JPEG_QUALITY,     quality,
                                   cv::IMWRITE_JPEG_OPTIMIZE,    0,
                                   cv::IMWRITE_JPEG_PROGRESSIVE, 0};
  try {
    if (!cv::imencode(".jpg", bgr, out, params)) return Status::Internal("JPEG encoding failed");
  } catch (const cv::Exception& e) {
    return Status::Internal(std::string("JPEG encoding failed: ") + e.what());
  }
  return std::string(out.begin(), out.end());
}

Result<std::string> EncodeDepthPng(const render::View& view, double max_depth_m) {
  cv::Mat grey(view.height, view.width, CV_8UC1);
  for (int y = 0; y < view.height; ++y) {
    for (int x = 0; x < view.width; ++x) {
      const double d = view.DepthAt(x, y);
      grey.at<uint8_t>(y, x) = d > 0 ? static_cast<uint8_t>(std::lround(
                                           255 * (1 - std::min(d, max_depth_m) / max_depth_m)))
                                     : 0;
    }
  }
  ASSIGN_OR_RETURN(std::vector<uint8_t> png,
                   EncodePng({view.width, view.height, 1, 8},
                             std::span<const uint8_t>(grey.data, grey.total()), 1));
  return std::string(png.begin(), png.end());
}

Result<std::string> DrawMapImage(const MapInput& in, const MapImageOptions& o) {
  if (o.size_px < 64 || o.size_px > 4096)
    return Status::InvalidArgument("map size_px must be in [64, 4096]");
  const int S = o.size_px;
  cv::Mat img(S, S, CV_8UC3, cv::Scalar(255, 255, 255));
  // The area: every point drawn, centred, at least min_extent_m wide, 10% margin.
  double x0 = in.pose.position[0], x1 = x0, z0 = in.pose.position[2], z1 = z0;
  auto grow = [&](const Vec3& p) {
    x0 = std::min(x0, p[0]);
    x1 = std::max(x1, p[0]);
    z0 = std::min(z0, p[2]);
    z1 = std::max(z1, p[2]);
  };
  for (const Vec3& p : in.path) grow(p);
  for (const Vec3& p : in.nodes) grow(p);
  const double extent = std::max({x1 - x0, z1 - z0, o.min_extent_m}) * 1.2;
  const double cx = (x0 + x1) / 2, cz = (z0 + z1) / 2, px_per_m = S / extent;
  auto to_px = [&](const Vec3& p) {
    return cv::Point(static_cast<int>(std::lround((p[0] - cx) * px_per_m + S / 2.0)),
                     static_cast<int>(std::lround((p[2] - cz) * px_per_m + S / 2.0)));
  };
  // The Mat holds RGB (it goes to base/png.h, not to OpenCV's BGR codecs).
  const cv::Scalar kPath(40, 120, 200), kNode(200, 40, 40), kAgent(30, 160, 30), kInk(0, 0, 0);
  for (size_t i = 1; i < in.path.size(); ++i) {
    cv::line(img, to_px(in.path[i - 1]), to_px(in.path[i]), kPath, 2, cv::LINE_AA);
  }
  const int r = std::max(6, S / 48);
  for (size_t i = 0; i < in.nodes.size(); ++i) {
    cv::Point c = to_px(in.nodes[i]);
    cv::circle(img, c, r, kNode, cv::FILLED, cv::LINE_AA);
    std::string label = std::to_string(i);
    int base = 0;
    cv::Size t = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base);
    cv::putText(img, label, c + cv::Point(-t.width / 2, t.height / 2), cv::FONT_HERSHEY_SIMPLEX,
                0.4, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  // The agent and its heading: forward = (-sin yaw, -cos yaw) in (x, z).
  cv::Point a = to_px(in.pose.position);
  const double arrow_m = 0.12 * extent;
  const Vec3 tip = in.pose.position + arrow_m * Forward(in.pose.yaw);
  cv::circle(img, a, r, kAgent, 2, cv::LINE_AA);
  cv::arrowedLine(img, a, to_px(tip), kAgent, 2, cv::LINE_AA, 0, 0.3);
  // Scale bar: the largest of 1, 2, 5 m that fits a quarter of the width.
  double bar_m = 1;
  for (double m : {1.0, 2.0, 5.0, 10.0, 20.0}) {
    if (m * px_per_m <= S / 4.0) bar_m = m;
  }
  const int y = S - 14, bx = 12, bw = static_cast<int>(std::lround(bar_m * px_per_m));
  cv::line(img, {bx, y}, {bx + bw, y}, kInk, 2);
  cv::line(img, {bx, y - 4}, {bx, y + 4}, kInk, 2);
  cv::line(img, {bx + bw, y - 4}, {bx + bw, y + 4}, kInk, 2);
  char label[32];
  std::snprintf(label, sizeof(label), "%g m", bar_m);
  cv::putText(img, label, {bx + bw + 6, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1,
              cv::LINE_AA);
  cv::putText(img, "N", {S - 20, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  // base/png.h: OpenCV's PNG writer spent 3.5 ms on this image at any level.
  ASSIGN_OR_RETURN(std::vector<uint8_t> png,
                   EncodePng({S, S, 3, 8}, std::span<const uint8_t>(img.data, img.total() * 3), 1));
  return std::string(png.begin(), png.end());
}

std::vector<std::vector<Marker>> CandidateMarkers(const std::vector<Candidate>& candidates,
                                                  int views) {
  std::vector<std::vector<Marker>> out(views);
  for (size_t i = 0; i < candidates.size(); ++i) {
    const Candidate& k = candidates[i];
    if (k.view >= 0 && k.view < views) out[k.view].push_back({k.u, k.v, static_cast<int>(i)});
  }
  return out;
}

}  // namespace agnav::agent

// The frontend's image health (FrontendStats): intensity, saturation, pixel noise, sharpness,
// smooth cells, black / blank and frozen frames, per camera, for the fault monitors.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "vifault/core/error.hpp"
#include "vifault/vio/frontend.hpp"

namespace vifault::vio {

namespace {

// max |a - b| <= max_diff for two 8-bit images of one size, stopping at the first pixel beyond
// it: a new frame differs from the last within its first row, so this costs almost nothing
// where a full cv::norm(NORM_INF) pass cost about 0.4 ms per image.
bool within_abs_diff(const cv::Mat& a, const cv::Mat& b, double max_diff) {
  const auto cols = static_cast<std::size_t>(a.cols);
  if (max_diff < 1.0) {  // integer pixels: within a fraction of a level means equal
    for (int r = 0; r < a.rows; ++r)
      if (std::memcmp(a.ptr<std::uint8_t>(r), b.ptr<std::uint8_t>(r), cols) != 0) return false;
    return true;
  }
  const int thr = max_diff >= 255.0 ? 255 : static_cast<int>(max_diff);
  for (int r = 0; r < a.rows; ++r) {
    const std::uint8_t* pa = a.ptr<std::uint8_t>(r);
    const std::uint8_t* pb = b.ptr<std::uint8_t>(r);
    int worst = 0;
    for (std::size_t c = 0; c < cols; ++c) worst = std::max(worst, std::abs(pa[c] - pb[c]));
    if (worst > thr) return false;
  }
  return true;
}

}  // namespace

// The mask responses are integers, so histograms give the median and the strongest-gradient
// decile exactly and in one pass.
ImageStatistics image_statistics(const cv::Mat& img) {
  ImageStatistics st;
  if (img.type() != CV_8UC1 || img.rows < 3 || img.cols < 3) return st;
  constexpr int kMaxResponse = 2040;  // |mask response| <= 8 x 255
  constexpr int kMaxGradient = 510;   // |gx| + |gy| <= 2 x 255
  std::array<std::uint32_t, kMaxResponse + 1> resp{};
  std::array<std::uint32_t, kMaxGradient + 1> grad_n{};
  std::array<std::uint32_t, kMaxGradient + 1> grad_lap{};
  constexpr int kCellsX = 16, kCellsY = 12;
  std::array<std::uint64_t, kCellsX * kCellsY> cell_resp{}, cell_sum{};
  std::array<std::uint32_t, kCellsX * kCellsY> cell_n{};
  std::uint32_t n = 0;
  for (int y = 1; y + 1 < img.rows; y += 4) {
    const int cy = std::min(kCellsY - 1, y * kCellsY / img.rows);
    const std::uint8_t* u = img.ptr<std::uint8_t>(y - 1);
    const std::uint8_t* m = img.ptr<std::uint8_t>(y);
    const std::uint8_t* d = img.ptr<std::uint8_t>(y + 1);
    int x = 1;
    for (int cx = 0; cx < kCellsX; ++cx) {
      const int x_end = std::min(img.cols - 1, (cx + 1) * img.cols / kCellsX);
      std::uint32_t sum_a = 0, sum_c = 0, cnt = 0;
      for (; x < x_end; x += 4) {
        const int c = m[x], l = m[x - 1], r = m[x + 1], t = u[x], b = d[x];
        const int corners = u[x - 1] + u[x + 1] + d[x - 1] + d[x + 1];
        const int edges = l + r + t + b;
        const int a = std::abs(corners - 2 * edges + 4 * c);
        ++resp[static_cast<std::size_t>(a)];
        sum_a += static_cast<std::uint32_t>(a);
        sum_c += static_cast<std::uint32_t>(c);
        ++cnt;
        const auto g = static_cast<std::size_t>(std::abs(r - l) + std::abs(b - t));
        ++grad_n[g];
        grad_lap[g] += static_cast<std::uint32_t>(std::abs(edges - 4 * c));
      }
      const auto cell = static_cast<std::size_t>(cy * kCellsX + cx);
      cell_resp[cell] += sum_a;
      cell_sum[cell] += sum_c;
      cell_n[cell] += cnt;
      n += cnt;
    }
  }
  if (n == 0) return st;
  std::uint32_t acc = 0;
  std::size_t median = 0;
  for (; median < resp.size(); ++median) {
    acc += resp[median];
    if (2 * acc >= n) break;
  }
  st.noise_dn = static_cast<double>(median) / (0.6745 * 6.0);
  // Cells whose mean response is below half the image's median, saturated ones left out
  // (clipped pixels are smooth too): no pixel noise there, covered or smeared.
  if (median > 0) {
    int smooth = 0, judged = 0;
    for (std::size_t k = 0; k < cell_n.size(); ++k) {
      if (cell_n[k] == 0) continue;
      const double mean = static_cast<double>(cell_sum[k]) / cell_n[k];
      if (mean > 247.0) continue;
      ++judged;
      if (2 * cell_resp[k] < median * cell_n[k]) ++smooth;
    }
    if (judged > 0) st.smooth_cells = static_cast<double>(smooth) / judged;
  }
  // The strongest decile, whole gradient bins from the top (at least n / 10 pixels).
  std::uint64_t sum_g = 0, sum_lap = 0;
  std::uint32_t taken = 0;
  for (std::size_t g = grad_n.size(); g-- > 1 && 10 * taken < n;) {
    taken += grad_n[g];
    sum_g += g * grad_n[g];
    sum_lap += grad_lap[g];
  }
  if (sum_g > 0) st.sharpness = static_cast<double>(sum_lap) / static_cast<double>(sum_g);
  return st;
}

void ImageHealth::judge(int cam, const cv::Mat& img, const CameraModel& m, FrontendStats& stats) {
  if (img.empty()) {
    stats.missing[cam] = true;
    return;
  }
  if (img.type() != CV_8UC1 || img.cols != m.width() || img.rows != m.height())
    throw InputError("frontend: cam" + std::to_string(cam) + " image at t_ns " +
                     std::to_string(stats.t_ns) + " is " + std::to_string(img.cols) + "x" +
                     std::to_string(img.rows) + " type " + std::to_string(img.type()) +
                     ", expected " + std::to_string(m.width()) + "x" + std::to_string(m.height()) +
                     " 8-bit grey (CV_8UC1)");
  std::uint64_t sum = 0, sum2 = 0, sat = 0;
  const auto level = static_cast<std::uint32_t>(cfg_.saturated_level);
  // 32-bit sums over row segments of at most 16384 pixels (16384 x 255^2 < 2^32), which the
  // compiler vectorizes.
  constexpr int kSegment = 16384;
  for (int r = 0; r < img.rows; ++r) {
    const std::uint8_t* row = img.ptr<std::uint8_t>(r);
    for (int c0 = 0; c0 < img.cols; c0 += kSegment) {
      const int c1 = std::min(img.cols, c0 + kSegment);
      std::uint32_t rs = 0, rs2 = 0, rsat = 0;
      for (int c = c0; c < c1; ++c) {
        const std::uint32_t v = row[c];
        rs += v;
        rs2 += v * v;
        rsat += v >= level ? 1u : 0u;
      }
      sum += rs;
      sum2 += rs2;
      sat += rsat;
    }
  }
  const double n = double(img.total());
  const double mean = double(sum) / n;
  stats.mean_intensity[cam] = mean;
  stats.std_intensity[cam] = std::sqrt(std::max(0.0, double(sum2) / n - mean * mean));
  stats.saturated_fraction[cam] = double(sat) / n;
  const ImageStatistics st = image_statistics(img);
  stats.noise_dn[cam] = st.noise_dn;
  stats.sharpness[cam] = st.sharpness;
  stats.smooth_cells[cam] = st.smooth_cells;
  stats.black[cam] = mean <= cfg_.black_max_mean;
  stats.blank[cam] = stats.black[cam] || stats.std_intensity[cam] <= cfg_.blank_max_std;
  const cv::Mat& last = last_raw_[cam];
  if (!last.empty() && last.size() == img.size()) {
    stats.frozen[cam] = within_abs_diff(img, last, cfg_.frozen_max_abs_diff);
  }
  if (!stats.frozen[cam]) img.copyTo(last_raw_[cam]);
  stats.used[cam] = !(stats.blank[cam] && cfg_.blank_as_missing) &&
                     !(stats.frozen[cam] && cfg_.frozen_as_missing);
}


}  // namespace vifault::vio

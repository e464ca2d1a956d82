#include "capture/blobs.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace mocap {

bool BlobOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  if (threshold < 0 || threshold > 254) return fail("threshold must be a grey level in 0..254");
  if (!std::isfinite(background) || background > 255) return fail("background must be < 0 (auto) or a grey level");
  if (background >= threshold) return fail("background must lie below the threshold");
  if (min_area < 1) return fail("min_area must be >= 1");
  if (max_area < min_area) return fail("max_area must be >= min_area");
  if (!(min_circularity >= 0 && min_circularity <= 1)) return fail("min_circularity must lie in [0, 1]");
  if (margin < 1 || margin > 8) return fail("margin must lie in 1..8");
  if (!(window_pad >= 0.5 && window_pad <= margin)) return fail("window_pad must lie in [0.5, margin]");
  if (saturation <= threshold || saturation > 255) return fail("saturation must lie in threshold+1..255");
  return true;
}

Status BlobDetector::Create(const BlobOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error("blob options: " + error);
  options_ = options;
  created_ = true;
  return Status::Ok();
}

Status BlobDetector::SetStaticMask(const uint8_t* mask, int width, int height, int stride) {
  if (!mask || width <= 0 || height <= 0 || stride < width)
    return Status::Error("static mask: bad image arguments (null data, size <= 0 or stride < width)");
  mask_.resize(static_cast<size_t>(width) * height);
  for (int y = 0; y < height; ++y)
    std::memcpy(mask_.data() + static_cast<size_t>(y) * width, mask + static_cast<size_t>(y) * stride, width);
  mask_width_ = width;
  mask_height_ = height;
  return Status::Ok();
}

int BlobDetector::Find(int i) {
  while (parent_[i] != i) {
    parent_[i] = parent_[parent_[i]];
    i = parent_[i];
  }
  return i;
}

void BlobDetector::ScanRow(const uint8_t* row, const uint8_t* mask_row, int width, int y) {
  const int t = options_.threshold;
  int start = -1;  // x where the open run began; -1 = none open
  int x = 0;
  auto on = [&](int k) { return row[k] > t && (!mask_row || mask_row[k] == 0); };
#if defined(__SSE2__)
  const __m128i bias = _mm_set1_epi8(static_cast<char>(0x80));
  const __m128i thr = _mm_set1_epi8(static_cast<char>(t ^ 0x80));  // unsigned > as signed > of biased bytes
  const __m128i zero = _mm_setzero_si128();
  while (x + 16 <= width) {
    if (start < 0 && x + 64 <= width) {
      // Sparse fast path: 64 dark pixels ruled out with one compare.
      const __m128i* p = reinterpret_cast<const __m128i*>(row + x);
      const __m128i m = _mm_max_epu8(_mm_max_epu8(_mm_loadu_si128(p), _mm_loadu_si128(p + 1)),
                                     _mm_max_epu8(_mm_loadu_si128(p + 2), _mm_loadu_si128(p + 3)));
      if (_mm_movemask_epi8(_mm_cmpgt_epi8(_mm_xor_si128(m, bias), thr)) == 0) {
        x += 64;
        continue;
      }
    }
    __m128i gt = _mm_cmpgt_epi8(_mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x)), bias), thr);
    if (mask_row)
      gt = _mm_and_si128(gt, _mm_cmpeq_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(mask_row + x)), zero));
    const unsigned bits = static_cast<unsigned>(_mm_movemask_epi8(gt));
    if (bits == 0) {
      if (start >= 0) runs_.push_back({y, start, x}), start = -1;
    } else if (bits == 0xFFFFu) {
      if (start < 0) start = x;
    } else {
      for (int k = 0; k < 16; ++k) {
        const bool b = (bits >> k) & 1u;
        if (b && start < 0) start = x + k;
        if (!b && start >= 0) runs_.push_back({y, start, x + k}), start = -1;
      }
    }
    x += 16;
  }
#endif
  for (; x < width; ++x) {
    const bool b = on(x);
    if (b && start < 0) start = x;
    if (!b && start >= 0) runs_.push_back({y, start, x}), start = -1;
  }
  if (start >= 0) runs_.push_back({y, start, width});
}

Status BlobDetector::Detect(const uint8_t* data, int width, int height, int stride, std::vector<Blob>* blobs,
                            BlobStats* stats) {
  if (!created_) return Status::Error("blob detector: Create was not called (or failed)");
  if (!data || !blobs || width <= 0 || height <= 0 || stride < width)
    return Status::Error("blob detector: bad image arguments (null data, size <= 0 or stride < width)");
  if (!mask_.empty() && (mask_width_ != width || mask_height_ != height))
    return Status::Error("blob detector: static mask is " + std::to_string(mask_width_) + "x" +
                         std::to_string(mask_height_) + " but the frame is " + std::to_string(width) + "x" +
                         std::to_string(height));
  blobs->clear();
  BlobStats local;
  BlobStats& st = stats ? *stats : local;
  st = BlobStats{};
  runs_.clear();
  parent_.clear();

  // Runs and 8-connected union over consecutive rows. The root of a component
  // is its lowest run index, i.e. its first run in raster order.
  int prev_begin = 0, prev_end = 0;
  for (int y = 0; y < height; ++y) {
    const int cur_begin = static_cast<int>(runs_.size());
    ScanRow(data + static_cast<size_t>(y) * stride, mask_.empty() ? nullptr : &mask_[static_cast<size_t>(y) * width],
            width, y);
    const int cur_end = static_cast<int>(runs_.size());
    for (int i = cur_begin; i < cur_end; ++i) parent_.push_back(i);
    int j = prev_begin;
    for (int i = cur_begin; i < cur_end; ++i) {
      const Run& r = runs_[i];
      // Previous-row runs ending before this one's diagonal neighbour cannot touch it or later ones.
      while (j < prev_end && runs_[j].x1 < r.x0) ++j;
      for (int k = j; k < prev_end && runs_[k].x0 <= r.x1; ++k) {
        const int a = Find(i), b = Find(k);
        if (a != b) parent_[std::max(a, b)] = std::min(a, b);
      }
    }
    prev_begin = cur_begin;
    prev_end = cur_end;
  }
  const int num_runs = static_cast<int>(runs_.size());
  st.runs = num_runs;

  // Compact component ids (roots precede their members), then runs grouped by component.
  root_of_.resize(num_runs);
  int num_components = 0;
  for (int i = 0; i < num_runs; ++i) {
    const int r = Find(i);
    root_of_[i] = r == i ? num_components++ : root_of_[r];
  }
  st.components = num_components;
  start_.assign(num_components + 1, 0);
  for (int i = 0; i < num_runs; ++i) ++start_[root_of_[i] + 1];
  for (int c = 0; c < num_components; ++c) start_[c + 1] += start_[c];
  order_.resize(num_runs);
  // Reuse parent_ as the fill cursor per component.
  parent_.assign(start_.begin(), start_.end() - 1);
  for (int i = 0; i < num_runs; ++i) order_[parent_[root_of_[i]]++] = i;

  for (int c = 0; c < num_components; ++c) {
    Blob blob;
    if (Measure(data, width, height, stride, start_[c], start_[c + 1] - start_[c], &blob, &st)) blobs->push_back(blob);
  }
  return Status::Ok();
}

namespace {
// sum of k^2 for k in [0, n]
double SumSquares(double n) { return n * (n + 1) * (2 * n + 1) / 6; }

// sqrt(lambda_min / lambda_max) of the 2x2 covariance [xx xy; xy yy].
double Circularity(double xx, double yy, double xy) {
  const double mean = 0.5 * (xx + yy), d = std::sqrt(0.25 * (xx - yy) * (xx - yy) + xy * xy);
  const double hi = mean + d, lo = std::max(0.0, mean - d);
  return hi > 0 ? std::sqrt(lo / hi) : 0.0;
}
}  // namespace

bool BlobDetector::Measure(const uint8_t* data, int width, int height, int stride, int first, int count, Blob* blob,
                           BlobStats* st) {
  const BlobOptions& o = options_;
  // Binary moments of the thresholded pixels, from the runs in closed form.
  double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  int x0 = width, y0 = height, x1 = -1, y1 = -1, peak = 0;
  for (int k = first; k < first + count; ++k) {
    const Run& r = runs_[order_[k]];
    const double len = r.x1 - r.x0, rx = 0.5 * len * (r.x0 + r.x1 - 1);
    n += len;
    sx += rx;
    sy += len * r.y;
    sxx += SumSquares(r.x1 - 1) - SumSquares(r.x0 - 1);
    syy += len * r.y * r.y;
    sxy += rx * r.y;
    x0 = std::min(x0, r.x0), x1 = std::max(x1, r.x1 - 1), y0 = std::min(y0, r.y), y1 = std::max(y1, r.y);
  }
  if (n < o.min_area || n > o.max_area) {
    ++st->rejected_area;
    return false;
  }
  const double bx = sx / n, by = sy / n;
  // Pixels are unit squares: their own variance 1/12 per axis keeps a 1x2 blob from scoring 0.
  const double bxx = sxx / n - bx * bx + 1.0 / 12, byy = syy / n - by * by + 1.0 / 12, bxy = sxy / n - bx * by;
  const int bw = x1 - x0 + 1, bh = y1 - y0 + 1;
  if (Circularity(bxx, byy, bxy) < o.min_circularity || static_cast<double>(bw) * bh > 8 * n + 64) {
    ++st->rejected_shape;
    return false;
  }
  for (int k = first; k < first + count; ++k) {
    const Run& r = runs_[order_[k]];
    const uint8_t* row = data + static_cast<size_t>(r.y) * stride;
    for (int x = r.x0; x < r.x1; ++x) peak = std::max<int>(peak, row[x]);
  }
  blob->saturated = peak >= o.saturation;
  blob->border = x0 == 0 || y0 == 0 || x1 == width - 1 || y1 == height - 1;
  if (blob->saturated && o.reject_saturated) {
    ++st->rejected_saturated;
    return false;
  }
  if (blob->border && o.reject_border) {
    ++st->rejected_border;
    return false;
  }

  // The window: the bounding box grown by the margin, clipped to the image;
  // own_ marks the blob's own thresholded pixels in it.
  const int m = o.margin;
  const int wx0 = std::max(0, x0 - m), wy0 = std::max(0, y0 - m);
  const int wx1 = std::min(width - 1, x1 + m), wy1 = std::min(height - 1, y1 + m);
  const int ww = wx1 - wx0 + 1, wh = wy1 - wy0 + 1;
  own_.assign(static_cast<size_t>(ww) * wh, 0);
  for (int k = first; k < first + count; ++k) {
    const Run& r = runs_[order_[k]];
    std::memset(&own_[static_cast<size_t>(r.y - wy0) * ww + (r.x0 - wx0)], 1, r.x1 - r.x0);
  }
  const bool masked = !mask_.empty();
  auto usable = [&](int x, int y) { return !masked || mask_[static_cast<size_t>(y) * width + x] == 0; };

  // One pass over the window: the background ring (the window's outer pixels
  // on the sides not clipped by the image, other blobs left out) and whether
  // another blob comes within `margin` pixels of this one.
  bool crowded = false;
  double ring_sum = 0;
  int ring_num = 0, lowest = 255;
  for (int y = wy0; y <= wy1; ++y) {
    const uint8_t* row = data + static_cast<size_t>(y) * stride;
    const bool edge_row = (y == wy0 && wy0 == y0 - m) || (y == wy1 && wy1 == y1 + m);
    for (int x = wx0; x <= wx1; ++x) {
      if (!usable(x, y)) continue;
      lowest = std::min<int>(lowest, row[x]);
      if (row[x] > o.threshold) {
        crowded |= !own_[static_cast<size_t>(y - wy0) * ww + (x - wx0)];
        continue;
      }
      if (edge_row || (x == wx0 && wx0 == x0 - m) || (x == wx1 && wx1 == x1 + m)) ring_sum += row[x], ++ring_num;
    }
  }
  const double b = o.background >= 0 ? o.background : ring_num > 0 ? ring_sum / ring_num : lowest;

  // Grey-weighted centroid over a disc around the current centre, twice; the
  // second pass also gives the second moments.
  const double radius = std::sqrt(n / std::numbers::pi) + o.window_pad;
  double cx = bx, cy = by, m0 = 0, mxx = 0, myy = 0, mxy = 0;
  for (int pass = 0; pass < 2; ++pass) {
    double s0 = 0, s1x = 0, s1y = 0, s2xx = 0, s2yy = 0, s2xy = 0;
    for (int y = wy0; y <= wy1; ++y) {
      const uint8_t* row = data + static_cast<size_t>(y) * stride;
      const double dy = y - cy;
      for (int x = wx0; x <= wx1; ++x) {
        const double dx = x - cx;
        if (dx * dx + dy * dy > radius * radius || !usable(x, y)) continue;
        if (row[x] > o.threshold && !own_[static_cast<size_t>(y - wy0) * ww + (x - wx0)]) continue;
        const double w = row[x] - b;
        s0 += w, s1x += w * dx, s1y += w * dy;
        s2xx += w * dx * dx, s2yy += w * dy * dy, s2xy += w * dx * dy;
      }
    }
    if (!(s0 > 0)) {
      ++st->rejected_shape;
      return false;
    }
    const double ex = s1x / s0, ey = s1y / s0;
    cx += ex, cy += ey;
    m0 = s0;
    // Moments about the new centre.
    mxx = s2xx / s0 - ex * ex, myy = s2yy / s0 - ey * ey, mxy = s2xy / s0 - ex * ey;
  }
  // Signed weights under a background estimate that is off (a ring brighter
  // than parts of the blob) can throw the centroid out of its own pixels.
  if (!(cx >= x0 - 0.5 && cx <= x1 + 0.5 && cy >= y0 - 0.5 && cy <= y1 + 0.5)) {
    ++st->rejected_shape;
    return false;
  }
  // One more pixel variance (1/12) per axis, as for the binary moments, so that
  // the few pixels of a 1-2 px spot cannot read as a strongly elongated one.
  blob->circularity = Circularity(std::max(mxx, 0.0) + 1.0 / 12, std::max(myy, 0.0) + 1.0 / 12, mxy);
  if (blob->circularity < o.min_circularity) {
    ++st->rejected_shape;
    return false;
  }
  blob->x = cx;
  blob->y = cy;
  blob->mass = m0;
  blob->peak = peak;
  blob->background = b;
  // A uniform disc of radius r has moment r^2/4 per axis; pixel integration adds 1/12.
  blob->radius = 2 * std::sqrt(std::max(0.0, 0.5 * (mxx + myy) - 1.0 / 12));
  blob->area = static_cast<int>(n);
  blob->x0 = x0, blob->y0 = y0, blob->x1 = x1, blob->y1 = y1;
  blob->crowded = crowded;
  double q = blob->circularity;
  if (blob->border) q *= 0.5;
  if (crowded) q *= 0.5;
  if (blob->saturated) q *= 0.8;
  blob->quality = q;
  return true;
}

Status StaticMaskFromFrames(const std::vector<const uint8_t*>& frames, int width, int height, int stride, int threshold,
                            int dilate, std::vector<uint8_t>* mask) {
  if (frames.empty() || frames.size() > 1024 || !mask)
    return Status::Error("static mask: need 1..1024 frames and an output");
  if (width <= 0 || height <= 0 || stride < width || threshold < 0 || threshold > 254 || dilate < 0 || dilate > 64)
    return Status::Error("static mask: bad arguments (size <= 0, stride < width, threshold or dilate out of range)");
  for (const uint8_t* f : frames)
    if (!f) return Status::Error("static mask: a null frame");
  const size_t pixels = static_cast<size_t>(width) * height;
  std::vector<uint8_t> over(pixels, 0), values(frames.size());
  const size_t mid = frames.size() / 2;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const size_t at = static_cast<size_t>(y) * stride + x;
      for (size_t i = 0; i < frames.size(); ++i) values[i] = frames[i][at];
      std::nth_element(values.begin(), values.begin() + mid, values.end());
      over[static_cast<size_t>(y) * width + x] = values[mid] > threshold ? 255 : 0;
    }
  // Separable max filter: rows, then columns.
  std::vector<uint8_t> tmp(pixels, 0);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      if (!over[static_cast<size_t>(y) * width + x]) continue;
      for (int k = std::max(0, x - dilate); k <= std::min(width - 1, x + dilate); ++k)
        tmp[static_cast<size_t>(y) * width + k] = 255;
    }
  mask->assign(pixels, 0);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      if (!tmp[static_cast<size_t>(y) * width + x]) continue;
      for (int k = std::max(0, y - dilate); k <= std::min(height - 1, y + dilate); ++k)
        (*mask)[static_cast<size_t>(k) * width + x] = 255;
    }
  return Status::Ok();
}

}  // namespace mocap

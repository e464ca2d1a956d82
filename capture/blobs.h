// Sub-pixel centroids of bright, roughly circular marker blobs in a grey image.
//
// Pipeline per frame (BlobDetector::Detect):
//  1. Sparse scan: each row is tested 16 pixels at a time (SSE2 compare +
//     movemask; scalar elsewhere) for pixels > threshold that the static mask
//     does not cover; those become runs [x0, x1) of the row.
//  2. Connected components over the runs (8-connectivity, union-find on run
//     indices; the image itself is never labelled).
//  3. Gates on the thresholded pixels: area in [min_area, max_area] and the
//     binary second-moment circularity sqrt(lambda_min / lambda_max) >= min_circularity
//     (a bar or a line fails it before any window is read), and a bounding box
//     of at most 8 x area + 64 pixels (a thin diagonal line).
//  4. Background-subtracted grey-weighted centroid: background b = the mean of
//     the ring of pixels around the blob's bounding box grown by `margin`
//     (or options.background when >= 0); the weights are I - b (signed, so
//     noise does not bias them) over a disc of radius sqrt(area / pi) + window_pad
//     around the binary centroid, which contains the whole antialiased spot;
//     pixels of other blobs and masked pixels are left out. The disc is
//     re-centred once on the refined centroid.
//  5. Second gate on the grey-weighted moments (circularity again).
//
// Coordinates: pixels, OpenCV convention (pixel centres at integers, x right,
// y down). Measured (tests/capture/blobs_test.cpp, bench/blobs_bench.cpp): on
// the studio's rendered 14 mm markers (radius 1.5-4 px at 1280x1024) 0.010 px
// RMS noise-free; with grey-level noise sigma 2, 0.014 px RMS, 2.75 x the
// Cramer-Rao bound (0.005 px) -- a grey-weighted centroid of a flat-topped disc
// weighs its uninformative interior too. About 50 us per 1280x1024 frame with
// 40 markers on one core, level with a bare SSE2 pass counting pixels over the
// threshold.
//
// Not thread-safe: one detector per thread (it owns the scratch buffers, so
// once warm a frame of similar content allocates nothing).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

struct BlobOptions {
  int threshold = 50;            // grey level; pixels strictly above it seed blobs (0..254)
  double background = -1;        // grey level; < 0: estimated per blob from the ring around it
  int min_area = 3;              // pixels over threshold, inclusive
  int max_area = 5000;           // pixels over threshold, inclusive
  double min_circularity = 0.5;  // sqrt(minor / major second moment), (0..1]; 0 = no gate
  int margin = 2;                // pixels between the thresholded blob and its background ring (1..8)
  double window_pad = 1;         // pixels: the centroid disc's radius is sqrt(area / pi) + window_pad
                                 // (0.5..margin); larger takes in more noise, smaller cuts dim rims
  int saturation = 255;          // grey level counted as saturated
  bool reject_saturated = false;
  bool reject_border = false;  // drop blobs whose thresholded pixels touch the image edge
  bool IsValid(std::string* error) const;
};

struct Blob {
  double x = 0, y = 0;                 // grey-weighted centroid, pixels (OpenCV convention)
  double radius = 0;                   // pixels: 2 sqrt((mxx + myy) / 2) of the grey-weighted second
                                       // moments, exact for a uniform disc
  double mass = 0;                     // sum of (I - background) over the centroid disc, grey levels * pixels
  double peak = 0;                     // brightest grey level of the blob
  double background = 0;               // grey level used
  double circularity = 0;              // sqrt(lambda_min / lambda_max) of the grey-weighted moments, (0..1]
  double quality = 0;                  // (0..1]: circularity, halved at the border or when crowded,
                                       // x0.8 when saturated. A clear studio marker scores 0.8-1 (the
                                       // perspective of a sphere near the image corners elongates it),
                                       // a half-occluded one about 0.6
  int area = 0;                        // pixels over threshold
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // bounding box of the thresholded pixels, inclusive
  bool saturated = false;              // some pixel >= options.saturation
  bool border = false;                 // thresholded pixels touch the image edge (centroid biased inwards)
  bool crowded = false;                // another blob's thresholded pixels lie within `margin` px of this
                                       // one's (left out of the centroid; its dim rim may still bias it)
};

struct BlobStats {
  int runs = 0;        // above-threshold runs found
  int components = 0;  // connected components before the gates
  int rejected_area = 0, rejected_shape = 0, rejected_saturated = 0, rejected_border = 0;
};

class BlobDetector {
 public:
  // Invalid options are refused here and by Detect (one line: the field and why).
  Status Create(const BlobOptions& options);
  const BlobOptions& options() const { return options_; }

  // Pixels with a nonzero mask byte are ignored (static reflections, lamps).
  // The mask must match the size of the frames later passed to Detect.
  Status SetStaticMask(const uint8_t* mask, int width, int height, int stride);
  void ClearStaticMask() {
    mask_.clear();
    mask_width_ = mask_height_ = 0;
  }

  // Detects the blobs of one grey frame (width x height bytes, rows `stride`
  // bytes apart, caller-owned) into *blobs (cleared first), in raster order of
  // their first pixel. Fails only on bad arguments or options.
  Status Detect(const uint8_t* data, int width, int height, int stride, std::vector<Blob>* blobs,
                BlobStats* stats = nullptr);

 private:
  struct Run {
    int y, x0, x1;  // [x0, x1) on row y
  };
  void ScanRow(const uint8_t* row, const uint8_t* mask_row, int width, int y);
  int Find(int i);
  bool Measure(const uint8_t* data, int width, int height, int stride, int first, int count, Blob* blob,
               BlobStats* stats);

  BlobOptions options_;
  bool created_ = false;
  std::vector<uint8_t> mask_;
  int mask_width_ = 0, mask_height_ = 0;
  // Scratch, reused across frames.
  std::vector<Run> runs_;
  std::vector<int> parent_;
  std::vector<int> order_;    // run indices grouped by component
  std::vector<int> start_;    // per component: first index into order_
  std::vector<int> root_of_;  // per run: compact component id
  std::vector<uint8_t> own_;  // window-sized: 1 where the pixel belongs to the blob measured
};

// A static mask from N frames of a scene without markers moving through it
// (or with them moving, N >= 3): the per-pixel median of the frames over
// `threshold`, dilated by `dilate` pixels (Chebyshev). mask is width*height
// bytes, 255 = ignore. frames[i] points at width x height bytes, `stride` apart.
Status StaticMaskFromFrames(const std::vector<const uint8_t*>& frames, int width, int height, int stride, int threshold,
                            int dilate, std::vector<uint8_t>* mask);

}  // namespace mocap

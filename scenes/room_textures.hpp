#pragma once
// The industrial room's textures: procedural 8-bit BGR images, each drawn from the random
// stream it is given (generate_industrial_room seeds one per texture by name).
#include <string>

#include <opencv2/core/mat.hpp>

#include "vifault/core/rng.hpp"

namespace room {

using vifault::Rng;

cv::Mat concrete(Rng& r, int size);
cv::Mat wall_panels(Rng& r, int size);
cv::Mat hazard(int size, int stripe);
cv::Mat poster(Rng& r, int w, int h);
cv::Mat sign(Rng& r, int w, int h, const std::string& text, bool dark);
cv::Mat door(Rng& r, int w, int h);
cv::Mat machine(Rng& r, int size);
cv::Mat cabinet(Rng& r, int size);
cv::Mat cardboard(Rng& r, int size);
cv::Mat perforated(int size, int base);
cv::Mat pegboard(Rng& r, int size);
cv::Mat ceiling_tiles(Rng& r, int size);
cv::Mat metal_bands(Rng& r, int size);
cv::Mat column_tex(Rng& r, int size);

}  // namespace room

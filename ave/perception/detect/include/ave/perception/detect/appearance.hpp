#pragma once
// What a detected person or object looks like, for telling the same one apart from others across
// frames and camera views (re-identification), without a learnt model: colour histograms.
#include "ave/perception/detect/detection.hpp"

#include <opencv2/core.hpp>

#include <vector>

namespace ave::perception::detect {

// Length of every descriptor appearance_descriptor returns.
inline constexpr int appearance_descriptor_size = 2 * (8 * 4 + 8);

// The box is shrunk first (the central 60 % of its width; 10 %..95 % of its height, dropping the
// head top and the ground under the feet) so background at the edges counts little, then split
// into an upper (torso) and lower (legs) half. Each half gives a hue x saturation histogram
// (8 x 4 bins, soft-assigned between neighbouring bins so a small shade change moves weight
// gradually) and a value histogram (8 bins), each normalised to sum 1 and square-rooted
// (Hellinger embedding: a dot product of two such blocks is their Bhattacharyya coefficient).
// The whole vector is then L2-normalised. Pixels are weighted by a horizontal Gaussian centred
// on the box, so the person counts more than what shows beside them.
// A box with no pixels inside the image gives a zero vector (distance 1 to everything).
// `bgr` is CV_8UC3; another type or an empty image throws ave::base::core::InputError ("image").
std::vector<float> appearance_descriptor(const cv::Mat& bgr, const BoxPx& box);

// 1 - cosine similarity of two descriptors, in [0, 1] (descriptors are non-negative): 0 for the
// same colours, 1 for nothing in common or a zero descriptor. Descriptors of different lengths
// throw std::invalid_argument (a programming error, not bad input).
double appearance_distance(const std::vector<float>& a, const std::vector<float>& b);

} // namespace ave::perception::detect

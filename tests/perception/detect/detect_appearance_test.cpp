// The appearance descriptor on PETS 2009 S2.L1 View_001 with its ground-truth boxes: the same
// person 10 frames (1.4 s) later is closer than two different people in the same frame.
#include "ave/base/core/error.hpp"
#include "ave/perception/detect/appearance.hpp"

#include "test_support.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace ave::perception::detect {
namespace {

namespace fs = std::filesystem;

TEST(Appearance, BasicProperties) {
  cv::Mat img(200, 100, CV_8UC3, cv::Scalar(30, 30, 200));                // red everywhere
  cv::rectangle(img, cv::Rect(0, 100, 100, 100), cv::Scalar(200, 40, 30), cv::FILLED);  // blue legs
  const BoxPx box{0, 0, 100, 200};
  const auto d = appearance_descriptor(img, box);
  ASSERT_EQ(d.size(), static_cast<std::size_t>(appearance_descriptor_size));
  double n = 0;
  for (float x : d) {
    EXPECT_GE(x, 0.0f);
    n += double(x) * x;
  }
  EXPECT_NEAR(n, 1.0, 1e-6);
  EXPECT_NEAR(appearance_distance(d, d), 0.0, 1e-6);
  // Swapping torso and legs colours is a different appearance.
  cv::Mat swapped;
  cv::flip(img, swapped, 0);
  const double swap_d = appearance_distance(d, appearance_descriptor(swapped, box));
  EXPECT_GT(swap_d, 0.2);
  EXPECT_LE(swap_d, 1.0);
  // Background beside the person counts little: a green border 15 % wide each side.
  cv::Mat framed = img.clone();
  cv::rectangle(framed, cv::Rect(0, 0, 15, 200), cv::Scalar(0, 255, 0), cv::FILLED);
  cv::rectangle(framed, cv::Rect(85, 0, 15, 200), cv::Scalar(0, 255, 0), cv::FILLED);
  EXPECT_LT(appearance_distance(d, appearance_descriptor(framed, box)), 0.02);
  // Nothing inside the image: a zero descriptor, at distance 1 from everything.
  const auto outside = appearance_descriptor(img, {500, 500, 50, 100});
  EXPECT_EQ(*std::max_element(outside.begin(), outside.end()), 0.0f);
  EXPECT_DOUBLE_EQ(appearance_distance(d, outside), 1.0);
  EXPECT_THROW(appearance_descriptor(cv::Mat(), box), base::core::InputError);
  EXPECT_THROW(appearance_descriptor(cv::Mat(10, 10, CV_8UC1), box), base::core::InputError);
  EXPECT_THROW(appearance_distance(d, std::vector<float>(3)), std::invalid_argument);
}

struct GtBox {
  int frame, id;
  BoxPx box;
};

TEST(Appearance, SamePersonAcrossFramesIsCloserThanDifferentPeople) {
  AVE_REQUIRE_SHARED_FILE(gt_path, "data/tracking/pets09-s2l1/gt/gt.txt");
  AVE_REQUIRE_SHARED_FILE(first, "data/tracking/pets09-s2l1/frames/View_001/000001.jpg");
  const fs::path frames = first.parent_path();
  constexpr int last_frame = 200, gap = 10;

  std::map<int, std::vector<GtBox>> by_frame;
  std::ifstream in(gt_path);
  for (std::string line; std::getline(in, line);) {
    std::stringstream ss(line);
    std::vector<double> v;
    for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
    ASSERT_GE(v.size(), 7u) << line;
    const int frame = static_cast<int>(v[0]);
    if (frame > last_frame || v[6] == 0) continue;  // no pixels / not evaluated
    by_frame[frame].push_back({frame, static_cast<int>(v[1]), {v[2], v[3], v[4], v[5]}});
  }
  ASSERT_GT(by_frame.size(), 150u);

  // Descriptor per (frame, id).
  std::map<std::pair<int, int>, std::vector<float>> desc;
  for (const auto& [frame, boxes] : by_frame) {
    const cv::Mat img = cv::imread((frames / fmt::format("{:06d}.jpg", frame)).string());
    ASSERT_FALSE(img.empty()) << frame;
    for (const auto& b : boxes) desc[{frame, b.id}] = appearance_descriptor(img, b.box);
  }

  std::vector<double> same, different;
  for (const auto& [frame, boxes] : by_frame) {
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      const auto& a = desc.at({frame, boxes[i].id});
      if (const auto later = desc.find({frame + gap, boxes[i].id}); later != desc.end())
        same.push_back(appearance_distance(a, later->second));
      for (std::size_t j = i + 1; j < boxes.size(); ++j) different.push_back(appearance_distance(a, desc.at({frame, boxes[j].id})));
    }
  }
  ASSERT_GT(same.size(), 500u);
  ASSERT_GT(different.size(), 1000u);

  // ROC AUC = P(a same-person distance < a different-people distance), ties half (Mann-Whitney).
  std::sort(different.begin(), different.end());
  double wins = 0;
  for (double s : same) {
    const auto lo = std::lower_bound(different.begin(), different.end(), s);
    const auto hi = std::upper_bound(lo, different.end(), s);
    wins += static_cast<double>(different.end() - hi) + 0.5 * static_cast<double>(hi - lo);
  }
  const double auc = wins / (static_cast<double>(same.size()) * static_cast<double>(different.size()));
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  std::cout << fmt::format("PETS09-S2L1 View_001 frames 1-{}: {} same-id pairs {} frames apart (median distance {:.3f}), "
                           "{} different-id pairs in one frame (median {:.3f}): ROC AUC {:.3f}\n",
                           last_frame, same.size(), gap, median(same), different.size(), median(different), auc);
  ::testing::Test::RecordProperty("roc_auc", fmt::format("{:.4f}", auc));
  EXPECT_GT(auc, 0.85);  // 0.93 when written
}

} // namespace
} // namespace ave::perception::detect

#pragma once
// One object found in one image: what every detector returns and what placement and tracking
// consume. Boxes are in the pixels of the image as given to the detector (CONVENTIONS.md: origin
// at the top-left corner of the top-left pixel, x right, y down), not clipped to the image.
#include <string>

namespace ave::perception::detect {

struct BoxPx {
  double x_px = 0, y_px = 0;  // top-left corner
  double w_px = 0, h_px = 0;  // >= 0

  double right_px() const { return x_px + w_px; }
  double bottom_px() const { return y_px + h_px; }
  // Where an upright person or vehicle touches the ground, seen from a camera above it.
  double foot_x_px() const { return x_px + 0.5 * w_px; }
  double foot_y_px() const { return y_px + h_px; }
  double area_px2() const { return w_px * h_px; }
};

// Intersection over union in [0, 1]; 0 when either box is empty.
double intersection_over_union(const BoxPx& a, const BoxPx& b);

struct Detection {
  int class_id = -1;      // index into the model's class names; -1 when the detector has none
  std::string label;      // class name, e.g. "person", "car" (COCO names for the shared models)
  double confidence = 0;  // [0, 1]
  BoxPx box;
};

} // namespace ave::perception::detect

#pragma once
// `ave detect IMAGE... [--model PATH] [--config CFG] [--names FILE] [--format F] [--input-size N]
//              [--resize M] [--conf X] [--nms X] [--agnostic] [--classes person,car,...] [--json]`
// Runs one ave::perception::detect::Detector over each image (EXIF orientation applied, as OpenCV reads it)
// and prints its detections in original-image pixels:
//   --json   one JSON array on stdout: [{"image": path, "width": W, "height": H,
//            "detections": [{"class": "dog", "class_id": 16, "confidence": 0.86,
//                            "box": [x, y, w, h]}, ...]}, ...], in argument order; an image that
//            cannot be read has "error" set, width and height null and no detections.
//   default  a table per image.
// Without --model, OpenCV's HOG people detector runs (with a warning). Exit code: 0 when every
// image was read; 3 (ExitCode::bad_input) when a model, config or names file is bad (nothing is
// processed) or when at least one image could not be read (the others are still processed).
#include <CLI/CLI.hpp>

namespace ave::app::cli {
void register_detect_command(CLI::App& app);
}

# ave_perception_detect: object detection on one image (OpenCV DNN: darknet YOLO cfg+weights, ONNX YOLOX /
# YOLOv5 / YOLOv8-v11; OpenCV's HOG people detector when no model is configured), and an
# appearance descriptor for re-identifying a detection across frames and views.
ave_library(ave_perception_detect
  SOURCES src/detection.cpp src/detector_options.cpp src/decode.cpp src/darknet_cfg.cpp src/detector.cpp
          src/appearance.cpp
  PUBLIC_DEPS ave_base_core ave_dep_opencv_dnn nlohmann_json::nlohmann_json
  PRIVATE_DEPS spdlog::spdlog fmt::fmt)

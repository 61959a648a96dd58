#include "orthocal/target/aruco_dictionary.h"

#include <opencv2/aruco/dictionary.hpp>

#include "orthocal/core/error.h"
#include "orthocal/json/json_input.h"

namespace orthocal::target {
namespace {

cv::Ptr<cv::aruco::Dictionary> Predefined(int opencv_id) {
  return cv::aruco::getPredefinedDictionary(opencv_id);
}

}  // namespace

const std::vector<std::string>& ArucoDictionaryNames() {
  // In the order of cv::aruco::PREDEFINED_DICTIONARY_NAME: the position is OpenCV's id.
  static const std::vector<std::string> names = {
      "DICT_4X4_50",         "DICT_4X4_100",       "DICT_4X4_250",       "DICT_4X4_1000",
      "DICT_5X5_50",         "DICT_5X5_100",       "DICT_5X5_250",       "DICT_5X5_1000",
      "DICT_6X6_50",         "DICT_6X6_100",       "DICT_6X6_250",       "DICT_6X6_1000",
      "DICT_7X7_50",         "DICT_7X7_100",       "DICT_7X7_250",       "DICT_7X7_1000",
      "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9", "DICT_APRILTAG_36h10",
      "DICT_APRILTAG_36h11"};
  return names;
}

ArucoDictionaryInfo GetArucoDictionary(const std::string& name) {
  const std::vector<std::string>& names = ArucoDictionaryNames();
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] != name) continue;
    const cv::Ptr<cv::aruco::Dictionary> d = Predefined(static_cast<int>(i));
    ArucoDictionaryInfo info;
    info.name = name;
    info.opencv_id = static_cast<int>(i);
    info.markers = d->bytesList.rows;
    info.bits = d->markerSize;
    return info;
  }
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  const std::string near = json::Nearest(name, names);
  throw InputError("unknown ArUco dictionary '" + name + "'" +
                   (near.empty() ? "" : "; did you mean '" + near + "'?") + " (OpenCV's are " +
                   list + ")");
}

std::vector<std::vector<int>> ArucoMarkerCells(const std::string& name, int count) {
  const ArucoDictionaryInfo info = GetArucoDictionary(name);
  if (count < 0 || count > info.markers) {
    throw InputError(name + " has " + std::to_string(info.markers) + " markers, not " +
                     std::to_string(count));
  }
  const cv::Ptr<cv::aruco::Dictionary> dictionary = Predefined(info.opencv_id);
  std::vector<std::vector<int>> out(static_cast<size_t>(count));
  for (int id = 0; id < count; ++id) {
    // One pixel per cell: OpenCV's own drawing of the marker, white 255.
    cv::Mat image;
    dictionary->drawMarker(id, info.bits + 2, image, 1);
    std::vector<int>& cells = out[static_cast<size_t>(id)];
    cells.reserve(image.total());
    for (int r = 0; r < image.rows; ++r) {
      for (int c = 0; c < image.cols; ++c)
        cells.push_back(image.at<unsigned char>(r, c) < 128 ? 1 : 0);
    }
  }
  return out;
}

}  // namespace orthocal::target

#pragma once
// OpenCV's predefined ArUco dictionaries (cv::aruco, in Debian's OpenCV 4.6 contrib), by the
// names OpenCV gives them: the markers of a ChArUco board. Only the names and the markers' cells
// are read here; no OpenCV header is needed to use them.

#include <string>
#include <vector>

namespace orthocal::target {

struct ArucoDictionaryInfo {
  std::string name;   // "DICT_4X4_50", ..., "DICT_APRILTAG_36h11"
  int opencv_id = 0;  // cv::aruco::PREDEFINED_DICTIONARY_NAME
  int markers = 0;    // how many markers it holds
  int bits = 0;       // data bits across a marker (4 for DICT_4X4_*)
};

// Every predefined dictionary's name, in OpenCV's order.
const std::vector<std::string>& ArucoDictionaryNames();
// Throws InputError naming the known dictionaries when `name` is not one of them.
ArucoDictionaryInfo GetArucoDictionary(const std::string& name);

// The cells of markers 0 .. count − 1, each (bits + 2) × (bits + 2) row-major with row 0 at the
// top of the upright marker, a black border one cell wide: 1 black, 0 white (OpenCV's drawMarker
// with one border bit). Throws InputError for a count beyond the dictionary.
std::vector<std::vector<int>> ArucoMarkerCells(const std::string& name, int count);

}  // namespace orthocal::target

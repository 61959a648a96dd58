#pragma once
// What the exports' writers share (camera_export.cc, rig_export.cc). Private to the interop
// module.

#include <initializer_list>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/interop/camera_export.h"

namespace orthocal::interop {

// "[1.0, 2.5e-07]": numbers a YAML or Python reader takes as floats, 15 significant digits.
std::string List(const std::vector<double>& values);
// The header comment of an export: its source, the fit's figures and frame rotation, each line
// starting with `comment`.
std::string Provenance(const ClassicalFit& f, const std::string& source, const char* comment);
// K, row by row.
std::vector<double> CameraMatrixRowMajor(const ClassicalFit& f);
// Throws InputError when the fit's model is none of `allowed`, naming `format`.
void Require(const ClassicalFit& f, std::initializer_list<ClassicalModel> allowed,
             const char* format);

// One camera of a Kalibr camchain ("camN:" and its fields), with T_cn_cnm1 when given.
std::string KalibrCamchainEntry(const ClassicalFit& f, int index, const std::string& overlaps,
                                const Eigen::Matrix4d* cn_from_cnm1);

}  // namespace orthocal::interop

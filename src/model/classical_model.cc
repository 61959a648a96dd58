#include "orthocal/model/classical_model.h"

namespace orthocal::model {

std::string ClassicalModelName(ClassicalModel model) {
  switch (model) {
    case ClassicalModel::kRadtan4:
      return "opencv-radtan-4";
    case ClassicalModel::kBrown5:
      return "opencv-5";
    case ClassicalModel::kRational8:
      return "opencv-rational-8";
    case ClassicalModel::kThinPrism12:
      return "opencv-thinprism-12";
    case ClassicalModel::kFisheye4:
      return "opencv-fisheye-4";
  }
  return "opencv";
}

std::optional<ClassicalModel> ClassicalModelFromName(const std::string& name) {
  for (ClassicalModel m :
       {ClassicalModel::kRadtan4, ClassicalModel::kBrown5, ClassicalModel::kRational8,
        ClassicalModel::kThinPrism12, ClassicalModel::kFisheye4}) {
    if (ClassicalModelName(m) == name) return m;
  }
  return std::nullopt;
}

}  // namespace orthocal::model

// observer_spec.cpp: the backbones and strides an observer can have, refused
// naming the field, and what a model file records of its training.
#include "nn/observer_spec.h"

#include "util/errors.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

std::string fieldOf(const std::string& backbone, int stride) {
  try {
    checkObserverArchitecture(backbone, stride);
  } catch (const InputError& e) {
    return e.field();
  }
  return "";
}

TEST(ObserverSpec, TheLightBackboneTakesStride4Or8AndResnet18Only8) {
  EXPECT_EQ(fieldOf("light", 4), "");
  EXPECT_EQ(fieldOf("light", 8), "");
  EXPECT_EQ(fieldOf("resnet18", 8), "");
  EXPECT_EQ(fieldOf("light", 16), "stride");
  EXPECT_EQ(fieldOf("resnet18", 4), "stride");
  EXPECT_EQ(fieldOf("vgg", 8), "backbone");
}

TEST(ObserverSpec, WhatAModelRecordsOfItsTraining) {
  const nlohmann::json none = nlohmann::json::object();
  EXPECT_FALSE(recordedTrainingViewAngleDeg(none).has_value());
  EXPECT_DOUBLE_EQ(learntOccludedPeak(none), 1.0);  // a model that never learnt hidden keypoints
  const nlohmann::json recorded = {{"training_views", {{"max_view_angle_deg", 42.5}}},
                                   {"visibility", {{"occluded_peak", 0.4}}}};
  ASSERT_TRUE(recordedTrainingViewAngleDeg(recorded).has_value());
  EXPECT_DOUBLE_EQ(*recordedTrainingViewAngleDeg(recorded), 42.5);
  EXPECT_DOUBLE_EQ(learntOccludedPeak(recorded), 0.4);
}

}  // namespace
}  // namespace hyperservo

#pragma once
// What is known of one keypoint in one image: the labeller's state (COCO's v)
// and an observer's, shared by annotations and observers.

namespace hyperservo {

// COCO's v: 0 not labelled, 1 labelled but occluded, 2 labelled and visible.
enum class Visibility { Unlabeled = 0, Occluded = 1, Visible = 2 };
// The next state in the cycle visible -> occluded -> unlabelled -> visible.
Visibility nextVisibility(Visibility visibility);
const char* visibilityName(Visibility visibility);

}  // namespace hyperservo

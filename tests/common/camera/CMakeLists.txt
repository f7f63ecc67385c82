semmap_add_test(camera_test
  SOURCES pinhole_camera_test.cpp pose_test.cpp rgbd_frame_test.cpp image_header_test.cpp
          class_probability_image_test.cpp
  DEPS semmap::camera)

semmap_add_library(camera
  SOURCES pose.cpp pinhole_camera.cpp normals.cpp rgbd_frame.cpp image_header.cpp image_decode.cpp
  DEPS semmap::core Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs)

# russ_sim: the virtual patient and examination room — analytic anatomy by seed, respiration and patient
# behaviour, ray-cast B-mode ultrasound of a convex probe, RGB-D depth camera, PNG output. Free of
# libtorch by design (layer 3).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(russ_sim
  geometry.cpp
  tissue.cpp
  anatomy.cpp
  patient.cpp
  world.cpp
  ultrasound.cpp
  rgbd.cpp
  image_io.cpp
)
target_link_libraries(russ_sim PUBLIC russ_common Eigen3::Eigen ${OpenCV_LIBS})
target_include_directories(russ_sim SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

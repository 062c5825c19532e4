find_package(Eigen3 REQUIRED NO_MODULE)
kvp_module(geometry DEPS kvp_core Eigen3::Eigen)

# gRPC services and messages (versioned packages), generated with protoc + grpc_cpp_plugin.
# Debian's gRPCConfig.cmake is not needed: grpc++ comes through pkg-config.
find_package(Protobuf REQUIRED)
pkg_check_modules(GRPCPP REQUIRED IMPORTED_TARGET grpc++)
find_program(LIGHTBOX_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)

set(proto_files
  lightbox/catalog/v1/catalog.proto
  lightbox/bricks/v1/bricks.proto
  lightbox/coordinator/v1/coordinator.proto
  grpc/health/v1/health.proto)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(gen_sources)
foreach(proto ${proto_files})
  string(REGEX REPLACE "\\.proto$" "" stem ${proto})
  set(outs ${gen_dir}/${stem}.pb.cc ${gen_dir}/${stem}.pb.h
           ${gen_dir}/${stem}.grpc.pb.cc ${gen_dir}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
    COMMAND protobuf::protoc
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${gen_dir} --grpc_out=${gen_dir}
      --plugin=protoc-gen-grpc=${LIGHTBOX_GRPC_CPP_PLUGIN}
      ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto} protobuf::protoc
    COMMENT "protoc ${proto}"
    VERBATIM)
  list(APPEND gen_sources ${gen_dir}/${stem}.pb.cc ${gen_dir}/${stem}.grpc.pb.cc)
endforeach()

add_library(lightbox_proto STATIC ${gen_sources})
# Generated code is not ours to warn about.
target_compile_options(lightbox_proto PRIVATE -w)
set_target_properties(lightbox_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(lightbox_proto PUBLIC ${gen_dir})
target_link_libraries(lightbox_proto PUBLIC protobuf::libprotobuf PkgConfig::GRPCPP)

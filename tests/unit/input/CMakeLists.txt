if(NOT TARGET lightbox_input)
  return()  # server/input left out
endif()
lightbox_add_gtest(input_test
  SOURCES SpaceMouseReportTest.cpp MotionMapperTest.cpp ReplaySourceTest.cpp
          SpaceMouseDeviceTest.cpp SpaceMouseControllerTest.cpp
  LIBS lightbox_input nlohmann_json::nlohmann_json
  LABELS input unit TIMEOUT 120)
target_compile_definitions(input_test PRIVATE
  LIGHTBOX_INPUT_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  LIGHTBOX_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")

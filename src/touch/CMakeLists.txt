# touch: pure computation (no threads, files or network): body clusters and tracked objects in,
# touch contacts, tracked touches with down/move/up events and their regions out (§4.4).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
flowput_module(touch SOURCES ${sources} PUBLIC_DEPS flowput::core flowput::perception PRIVATE_DEPS nlohmann_json::nlohmann_json)

# Imported header-only targets: Eigen3::Eigen glm::glm doctest::doctest nlohmann_json::nlohmann_json
# stb::headers tinygltf::headers. Natively from Debian's package configs; under Emscripten from a
# shim include dir of symlinks into /usr/include, because em++ must not see the host's glibc headers
# (-isystem /usr/include breaks its sysroot) and Debian's TinyGLTF config is an x86-64 shared library.
if(NOT EMSCRIPTEN)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(glm REQUIRED)
  find_package(nlohmann_json 3.2 REQUIRED)
  if(ICOMP_BUILD_TESTS)
    find_package(doctest REQUIRED)
  endif()
  find_path(STB_IMAGE_INCLUDE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED)
  find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
  if(NOT TARGET stb::headers)
    add_library(stb::headers INTERFACE IMPORTED)
    set_target_properties(stb::headers PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${STB_IMAGE_INCLUDE_DIR}")
    add_library(tinygltf::headers INTERFACE IMPORTED)
    set_target_properties(tinygltf::headers PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${TINYGLTF_INCLUDE_DIR}"
      INTERFACE_LINK_LIBRARIES "nlohmann_json::nlohmann_json;stb::headers")
  endif()
else()
  set(ICOMP_DEBIAN_INCLUDE_ROOT "/usr/include" CACHE PATH "host include dir holding the header-only deps")
  set(_shim "${CMAKE_BINARY_DIR}/debian-shim/include")
  file(MAKE_DIRECTORY "${_shim}")
  foreach(p IN ITEMS eigen3/Eigen eigen3/unsupported glm doctest nlohmann tiny_gltf.h
                     stb/stb_image.h stb/stb_image_write.h)
    get_filename_component(n "${p}" NAME)
    if(NOT EXISTS "${ICOMP_DEBIAN_INCLUDE_ROOT}/${p}")
      message(FATAL_ERROR "missing ${ICOMP_DEBIAN_INCLUDE_ROOT}/${p}: run scripts/setup.sh")
    endif()
    file(CREATE_LINK "${ICOMP_DEBIAN_INCLUDE_ROOT}/${p}" "${_shim}/${n}" SYMBOLIC)
  endforeach()
  foreach(t IN ITEMS Eigen3::Eigen glm::glm doctest::doctest nlohmann_json::nlohmann_json stb::headers tinygltf::headers)
    add_library(${t} INTERFACE IMPORTED)
    set_target_properties(${t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_shim}")
  endforeach()
  # emscripten 3.1.6's JS optimizer needs 'acorn', which Debian ships in /usr/share/nodejs.
  if(NOT DEFINED ENV{NODE_PATH} AND EXISTS /usr/share/nodejs/acorn)
    set(CMAKE_CXX_LINKER_LAUNCHER ${CMAKE_COMMAND} -E env NODE_PATH=/usr/share/nodejs)
  endif()
endif()

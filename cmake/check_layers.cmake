# Rejects an #include that crosses the layers the wrong way. Run as a script:
#   cmake -DROOT=<source dir> -P cmake/check_layers.cmake
# Layers, lowest first, with what each may include (every layer may include itself):
#   lib/core      nothing else: plain types, the calibration, the radiance-field interface
#   msgs          lib/core
#   lib/graph     lib/core
#   lib/io        lib/core
#   lib/geometry  lib/core, lib/io
#   lib/illum     lib/core, lib/io, lib/geometry
#   lib/render    lib/core, lib/io, lib/geometry, lib/illum
#   lib/eval      lib/core, lib/io, lib/geometry, lib/illum, lib/render
#   nodes/<n>     lib/*, msgs, and only its own folder of nodes/
#   apps          lib/*, msgs, apps (never a node: nodes register themselves at link time)
# tests/ and bench/ may include anything. A violation fails with the file and the include.
cmake_minimum_required(VERSION 3.22)
if(NOT ROOT)
  message(FATAL_ERROR "check_layers.cmake: set -DROOT=<source dir>")
endif()

set(allowed_core "core")
set(allowed_msgs "msgs;core")
set(allowed_graph "graph;core")
set(allowed_io "io;core")
set(allowed_geometry "geometry;io;core")
set(allowed_illum "illum;geometry;io;core")
set(allowed_render "render;illum;geometry;io;core")
set(allowed_eval "eval;render;illum;geometry;io;core")
set(lib_layers "core;graph;io;geometry;illum;render;eval")

# The layer a path (relative to ROOT) belongs to: core, msgs, ..., node:<name>, apps, or "".
function(layer_of path out)
  if(path MATCHES "^lib/([a-z_]+)/")
    set(${out} "${CMAKE_MATCH_1}" PARENT_SCOPE)
  elseif(path MATCHES "^msgs/")
    set(${out} "msgs" PARENT_SCOPE)
  elseif(path MATCHES "^nodes/([a-z0-9_]+)/")
    set(${out} "node:${CMAKE_MATCH_1}" PARENT_SCOPE)
  elseif(path MATCHES "^apps/")
    set(${out} "apps" PARENT_SCOPE)
  else()
    set(${out} "" PARENT_SCOPE)
  endif()
endfunction()

file(GLOB_RECURSE sources RELATIVE "${ROOT}"
     "${ROOT}/lib/*.h" "${ROOT}/lib/*.cpp" "${ROOT}/msgs/*.h" "${ROOT}/msgs/*.cpp"
     "${ROOT}/nodes/*.h" "${ROOT}/nodes/*.cpp" "${ROOT}/apps/*.h" "${ROOT}/apps/*.cpp")
set(violations "")
foreach(src IN LISTS sources)
  layer_of("${src}" from)
  if(from STREQUAL "")
    continue()
  endif()
  file(STRINGS "${ROOT}/${src}" includes REGEX "^[ \t]*#[ \t]*include[ \t]*\"")
  foreach(line IN LISTS includes)
    string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*\"([^\"]+)\".*" "\\1" inc "${line}")
    layer_of("${inc}" to)
    if(to STREQUAL "" OR to STREQUAL from)
      continue()
    endif()
    set(ok FALSE)
    if(from MATCHES "^node:" OR from STREQUAL "apps")
      if(to STREQUAL "msgs" OR to IN_LIST lib_layers)
        set(ok TRUE)
      endif()
    elseif(DEFINED allowed_${from})
      if(to IN_LIST allowed_${from})
        set(ok TRUE)
      endif()
    endif()
    if(NOT ok)
      string(APPEND violations "\n  ${src} includes ${inc} (layer ${from} may not include ${to})")
    endif()
  endforeach()
endforeach()
if(violations)
  message(FATAL_ERROR "relume layering: an include crosses the layers the wrong way "
                      "(cmake/check_layers.cmake lists what each may include):${violations}")
endif()

# The IDL types, generated at build time for both vendors from one file.
set(COBSP_IDL ${CMAKE_CURRENT_SOURCE_DIR}/cobsp_messages.idl)

# Fast DDS: fastddsgen (plain type names; not -typeros2, which Cyclone would
# not match).
set(fastdds_dir ${CMAKE_CURRENT_BINARY_DIR}/fastdds)
set(fastdds_outputs
    ${fastdds_dir}/cobsp_messages.cxx
    ${fastdds_dir}/cobsp_messages.h
    ${fastdds_dir}/cobsp_messagesPubSubTypes.cxx
    ${fastdds_dir}/cobsp_messagesPubSubTypes.h)
add_custom_command(
  OUTPUT ${fastdds_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${fastdds_dir}
  COMMAND ${COBSP_FASTDDSGEN} -replace -d ${fastdds_dir} ${COBSP_IDL}
  DEPENDS ${COBSP_IDL}
  COMMENT "fastddsgen ${COBSP_IDL}"
  VERBATIM)
add_library(cobsp_idl_fastdds STATIC ${fastdds_outputs})
target_include_directories(cobsp_idl_fastdds SYSTEM PUBLIC ${fastdds_dir})
target_link_libraries(cobsp_idl_fastdds PUBLIC fastrtps fastcdr)
target_compile_features(cobsp_idl_fastdds PUBLIC cxx_std_20)
set_target_properties(cobsp_idl_fastdds PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Cyclone DDS: idlc, in its own binary folder (the header names collide).
add_subdirectory(cyclone)

# The bundled design's runtime controller, generated at build time by kestrel itself
# (kestrel dualstage design + kestrel codegen --design) in double and float, compiled with the
# flags a target build would use. Tests close the loop through it; benchmarks time its step.
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR})
set(gen_config ${PROJECT_SOURCE_DIR}/data/dualstage/default.json)
file(GLOB gen_frf ${PROJECT_SOURCE_DIR}/data/frf/*.csv)  # W1 is fitted to these
add_custom_command(
  OUTPUT ${gen_dir}/isp_double.hpp ${gen_dir}/isp_double.cpp ${gen_dir}/isp_float.hpp
         ${gen_dir}/isp_float.cpp
  COMMAND kestrel dualstage design --config ${gen_config} --out ${gen_dir}/design
  COMMAND kestrel codegen --design ${gen_dir}/design/design.json --name isp_double
          --namespace kestrel_generated --out ${gen_dir}
  COMMAND kestrel codegen --design ${gen_dir}/design/design.json --name isp_float
          --precision float --namespace kestrel_generated --out ${gen_dir}
  DEPENDS kestrel ${gen_config} ${gen_frf}
  COMMENT "Generating the bundled dual-stage controller (kestrel codegen --design)"
  VERBATIM)
add_library(kestrel_generated_isp STATIC ${gen_dir}/isp_double.cpp ${gen_dir}/isp_float.cpp)
target_include_directories(kestrel_generated_isp PUBLIC ${gen_dir})
target_compile_features(kestrel_generated_isp PRIVATE cxx_std_17)
target_compile_options(kestrel_generated_isp PRIVATE
  -ffp-contract=off -Wall -Wextra -Wpedantic -Werror -Wconversion -Wdouble-promotion -Wshadow)

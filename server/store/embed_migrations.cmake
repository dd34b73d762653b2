# Writes a C++ source holding every migrations/NNNN_*.sql file, so the binary carries its
# schema (a deployed handkin must not need the source tree). Run at build time by
# server/CMakeLists.txt whenever a migration changes.
file(GLOB files "${MIGRATIONS_DIR}/[0-9][0-9][0-9][0-9]_*.sql")
list(SORT files)
set(out "// Generated from migrations/*.sql by server/store/embed_migrations.cmake.\n")
string(APPEND out "#include \"server/store/database.h\"\n\nnamespace handkin {\n\n")
string(APPEND out "const std::vector<Migration>& Migrations() {\n")
string(APPEND out "  static const std::vector<Migration> migrations = {\n")
foreach(f ${files})
  get_filename_component(name "${f}" NAME)
  string(SUBSTRING "${name}" 0 4 number)
  math(EXPR number "${number}")  # strips the leading zeros
  file(READ "${f}" sql)
  string(APPEND out "      {${number}, \"${name}\", R\"handkin_sql(${sql})handkin_sql\"},\n")
endforeach()
string(APPEND out "  };\n  return migrations;\n}\n\n}  // namespace handkin\n")
file(WRITE "${OUTPUT}.tmp" "${out}")
execute_process(COMMAND ${CMAKE_COMMAND} -E copy_if_different "${OUTPUT}.tmp" "${OUTPUT}")

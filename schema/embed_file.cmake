# Writes a C++ source defining `const char* const NAME` with the contents of INPUT.
# Run with -DINPUT=... -DOUTPUT=... -DNAME=... -DNAMESPACE=...
file(READ "${INPUT}" text)
file(WRITE "${OUTPUT}.tmp" "// generated from ${INPUT}; do not edit\nnamespace ${NAMESPACE} {\nextern const char* const ${NAME};\nconst char* const ${NAME} = R\"herdlab_embed(${text})herdlab_embed\";\n}\n")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)

# Every "Eq X.Y" and "§N.M" in the code, the docs and the CLI's --help resolves to docs/science.md
# (scripts/check_citations.py; PERFUSE_CLI from the test environment gives it the program's --help).
perfuse_add_pytest(docs_citations tests/docs)
set_tests_properties(docs_citations PROPERTIES LABELS "python;docs")

# expect: top level: the file is empty (no YAML document)
# nothing else here

# expect: not valid YAML: not UTF-8 text
name: caféÿþ

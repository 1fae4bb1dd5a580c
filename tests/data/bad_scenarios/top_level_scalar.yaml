# expect: top level: must be a mapping, got 'just some words'
just some words

# Redocly CLI's rules for openapi/openapi.json (.ci/contract lints it and
# fails on any error). The recommended set, as it is: no rule is turned
# off. Warnings that remain are reported, not failed on.
extends:
  - recommended

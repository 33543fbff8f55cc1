# The author's network width (conv 32/48/64/128, FC 200/200/200): the `width` ablation factor's level, as a
# configuration for `bench reaching --config assets/configs/author-width.yaml` (see docs/results.md, "Width").
train:
  net:
    channels: [32, 48, 64, 128]
    hidden: [200, 200, 200]

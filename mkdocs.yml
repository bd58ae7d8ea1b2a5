site_name: sea-arm
site_description: Series elastic actuators for social-robot arms in PyBullet
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Running scenarios: usage.md
  - In Python and your own loop: python.md
  - Your own robot: your-robot.md
  - The model: model.md
  - Reproducing the paper: paper.md
  - Designing the spring: spring.md
  - Designing a whole arm: design-arm.md
  - Identification and the servos: identification.md
  - The servos beyond the ideal: servo.md
  - Safety: safety.md
  - Safety campaigns: campaigns.md
  - Looking at a run: viewing.md
  - Gymnasium: gym.md
  - Validation against MuJoCo: validation.md
  - The benchmark: benchmark.md
  - Configuration keys: keys.md
  - API reference: api.md
  - Layout and development: development.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
            heading_level: 2
            merge_init_into_class: true

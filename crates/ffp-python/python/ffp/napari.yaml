name: ffp
display_name: ffp
contributions:
  commands:
    - id: ffp.get_reader
      python_name: ffp._napari:get_reader
      title: Open a volume with ffp
    - id: ffp.fourier_projection
      python_name: ffp._napari:FourierProjectionWidget
      title: Fourier projection
  readers:
    - command: ffp.get_reader
      filename_patterns: ["*.nrrd", "*.nhdr", "*.mha", "*.mhd", "*.nii", "*.nii.gz", "*.hdr"]
      accepts_directories: true
  widgets:
    - command: ffp.fourier_projection
      display_name: Fourier projection

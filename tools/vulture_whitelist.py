"""Uses that vulture (`make lint`'s dead-code check, pyproject's [tool.vulture]) cannot see:
attributes a library reads after we set them, names a framework looks up. Nothing imports
this file; vulture reads it with the code, and each line counts as a use."""
# ruff: noqa: B018, F821
_.description  # argparse.ArgumentParser prints it (check_command, grade/cli)
_.depth_func, _.front_face  # moderngl.Context state: property setters
_.viewport_width, _.viewport_height  # pyrender.OffscreenRenderer reads them (bench child)
_.linkname  # tarfile.TarInfo: written into the archive (tests/test_hostile_input.py)
_.handle_starttag, _.handle_endtag, _.handle_data  # html.parser.HTMLParser calls them
model_config  # pydantic reads a model's configuration from it
pytestmark  # pytest reads a test module's marks from it
cli_gpu  # tests/test_matrix.py: a fixture asked for by name, for what it patches
_.startup_s, _.grading_s, _.total_s  # grade/runner.Timing: measured, not yet read (issue 18)
_.namespaced, namespace  # trimesh.resolvers.Resolver: a glTF loader calls it (meshes._folder_files)

# An object set of one's own (bench.objects.config): the 20 YCB objects and a toy cube from a
# mesh file, the cube held out with the 4 unseen YCB objects. Select it with
#   python -m bench 'hydra.searchpath=[file://examples/custom_object/conf]' objects=ycb_and_cube
name: ycb_and_cube
members: [all, toy_cube]          # object and set names
unseen: [unseen, toy_cube]        # held out of training (test_unseen)
define:
  toy_cube:                       # a 57 mm cube (a Rubik's cube's size), origin at its base
    mesh: examples/custom_object/meshes/toy_cube.obj   # .obj, .stl or .ply; relative: from the checkout
    mass: 0.09                    # kg
    shape: box                    # the grasp family of its synthetic demonstrations
    scale: 1.0                    # file units to metres (0.001 for a file in mm)

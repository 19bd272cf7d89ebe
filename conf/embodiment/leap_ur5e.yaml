# Embodiment registered as 'leap_ur5e' in bench.embodiments.EMBODIMENTS.
name: leap_ur5e
# Folder holding MuJoCo Menagerie robot folders; exported as MENAGERIE_ROOT when set.
# null: $MENAGERIE_ROOT, then ../shared/menagerie beside the checkout, then a download.
menagerie_root: null

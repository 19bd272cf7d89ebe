# Embodiment registered as 'allegro_gen3' in bench.embodiments.EMBODIMENTS.
name: allegro_gen3
# Folder holding MuJoCo Menagerie robot folders; exported as MENAGERIE_ROOT when set.
# null: $MENAGERIE_ROOT, then ../shared/menagerie beside the checkout, then a download.
menagerie_root: null
